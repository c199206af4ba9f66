#version 330 core
// integers, scene default: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform int count;
uniform uint mask;
layout(location = 0) out vec4 color;

void main()
{
    int so_sub_0 = int(quad_uv.x * 100.0) - 50;
    int so_sub_1 = int(quad_uv.y * 37.0) - 11;
    uvec2 so_to_uint_2 = uvec2(abs(quad_uv) * 1000.0);
    uvec2 so_add_5 = so_to_uint_2 / uvec2(7u, 7u) + so_to_uint_2 % uvec2(3u, 3u) + (so_to_uint_2 >> 1u);
    uvec2 so_add_3 = so_add_5 + (so_to_uint_2 << (mask & 31u)) + max(so_to_uint_2, uvec2(mask, mask));
    int so_add_6 = so_sub_0 / 7 + (so_sub_0 - 5 * (so_sub_0 / 5));
    int so_sub_7 = so_add_6 + (so_sub_1 - count * (so_sub_1 / count)) - (so_sub_0 << 2);
    int so_add_8 = so_sub_7 + (so_sub_1 >> 1) + (so_sub_0 & so_sub_1) + (so_sub_0 | 3);
    int so_add_4 = so_add_8 + (so_sub_0 ^ so_sub_1) + ~so_sub_0;
    ivec3 so_clamp_9 = clamp(ivec3(so_sub_0, so_sub_1, count), ivec3(-2), ivec3(5));
    ivec3 so_min_10 = min(ivec3(so_sub_0, so_sub_1, count), ivec3(3, 3, 3));
    ivec3 so_add_11 = abs(ivec3(so_sub_0, so_sub_1, count)) + so_min_10 + so_clamp_9;
    vec3 so_mul_12 = vec3(so_add_11 + sign(ivec3(so_sub_0, so_sub_1, count))) * 0.01;
    color = vec4(so_mul_12 + float(so_add_3.x + so_add_3.y) * 0.001, float(so_add_4) * 0.001 + float(bool(so_add_4)));
}

// main: approximately 58 instruction slots used (0 texture, 58 arithmetic), 13 temporaries
