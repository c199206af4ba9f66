#version 450
// view_dependent_bump, scene default: GLSL 450 for Vulkan fragment shader, written by shadeonce

layout(location = 0) in vec2 so_varying_uv;
layout(location = 1) in vec3 view_ts;
layout(location = 2) in vec3 light_ts;
layout(std140, set = 0, binding = 1) uniform so_FragmentUniforms
{
    float strength;  // offset 0
    vec3 ambient;  // offset 16
    vec3 light_color;  // offset 32
};
layout(set = 0, binding = 2) uniform sampler2D normal_map;
layout(set = 0, binding = 3) uniform sampler2D albedo_map;
layout(location = 0) out vec4 color;

void main()
{
    vec4 albedo = texture(albedo_map, so_varying_uv);
    vec3 n = texture(normal_map, so_varying_uv).xyz * 2.0 - 1.0;
    vec2 so_max_2 = max(vec2(dot(view_ts, view_ts), dot(light_ts, light_ts)), vec2(1.1754943508222875e-38));
    vec3 view = view_ts * inversesqrt(so_max_2.x);
    float scale = 1.0 - abs(view.z);
    vec3 light = light_ts * inversesqrt(so_max_2.y);
    vec2 so_add_6 = n.xy + strength * scale * light.xy * dot(view, light);
    float so_max_9 = max(dot(vec3(so_add_6, n.z), vec3(so_add_6, n.z)), 1.1754943508222875e-38);
    vec3 perturbed_normal = vec3(so_add_6, n.z) * inversesqrt(so_max_9);
    float diffuse = clamp(dot(perturbed_normal, light), 0.0, 1.0);
    color = vec4(albedo.xyz * (ambient + light_color * diffuse), albedo.w);
}

// main: approximately 27 instruction slots used (2 texture, 25 arithmetic), 10 temporaries
