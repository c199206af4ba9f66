#version 330 core
// functions, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform vec3 key_light;
uniform vec3 fill_light;
uniform sampler2D detail_map;  // texture unit 0
layout(location = 0) out vec4 color;

float lambert(vec3 normal, vec3 light)
{
    return max(dot(normal, light), 0.0);
}

vec3 shade(vec3 normal, vec3 light, vec3 albedo)
{
    return albedo * lambert(normal * inversesqrt(max(dot(normal, normal), 1.1754943508222875e-38)), light);
}

void main()
{
    vec4 so_sample_0 = texture(detail_map, quad_uv);
    vec3 so_mul_1 = shade(vec3(quad_uv.yx, 1.0), fill_light, so_sample_0.xyz) * 0.25;
    color = vec4(shade(vec3(quad_uv, 1.0), key_light, so_sample_0.xyz) + so_mul_1, 1.0);
}

// main: approximately 13 instruction slots used (1 texture, 12 arithmetic), 2 temporaries
