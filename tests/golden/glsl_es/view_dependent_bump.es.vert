#version 300 es
// view_dependent_bump, scene default: GLSL ES 3.00 vertex shader, written by shadeonce

precision highp float;
precision highp int;
precision highp sampler2D;

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec4 tangent;
layout(location = 3) in vec2 uv;
uniform mat4 model;
uniform mat3 normal_matrix;
uniform mat4 view_proj;
uniform vec3 eye_pos;
uniform vec4 light_pos;
out vec2 so_varying_uv;
out vec3 view_ts;
out vec3 light_ts;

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
