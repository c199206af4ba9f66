#version 450
// view_dependent_bump, scene default: GLSL 450 for Vulkan vertex shader, written by shadeonce

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec4 tangent;
layout(location = 3) in vec2 uv;
layout(std140, set = 0, binding = 0) uniform so_VertexUniforms
{
    mat4 model;  // offset 0
    mat3 normal_matrix;  // offset 64
    mat4 view_proj;  // offset 112
    vec3 eye_pos;  // offset 176
    vec4 light_pos;  // offset 192
};
layout(location = 0) out vec2 so_varying_uv;
layout(location = 1) out vec3 view_ts;
layout(location = 2) out vec3 light_ts;

void main()
{
    vec4 world = model * vec4(position, 1.0);
    vec3 tangent_ws = normalize((model * vec4(tangent.xyz, 0.0)).xyz);
    vec3 to_eye = eye_pos - world.xyz;
    vec3 normal_ws = normalize(normal_matrix * normal);
    vec3 bitangent_ws = cross(normal_ws, tangent_ws) * tangent.w;
    vec3 to_light = light_pos.xyz - world.xyz;
    gl_Position = view_proj * world;
    so_varying_uv = uv;
    view_ts = vec3(dot(tangent_ws, to_eye), dot(bitangent_ws, to_eye), dot(normal_ws, to_eye));
    light_ts = vec3(dot(tangent_ws, to_light), dot(bitangent_ws, to_light), dot(normal_ws, to_light));
}

// main: approximately 16 instruction slots used (0 texture, 16 arithmetic), 6 temporaries
