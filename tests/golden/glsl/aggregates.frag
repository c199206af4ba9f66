#version 330 core
// aggregates, scene default: GLSL 330 core fragment shader, written by shadeonce

struct Light
{
    vec3 position;
    vec3 color;
    bool on;
};

struct Falloff
{
    float weights[3];
    int steps;
};

in vec2 quad_uv;
uniform Light lights[4];
uniform float gains[4];
uniform bool masks[3];
uniform vec2 offsets[2];
uniform Falloff falloff;
uniform Light key;
layout(location = 0) out vec4 color;

void main()
{
    int so_sub_0 = int(quad_uv.x * 6.0) - 1;
    int so_clamp_1 = clamp(so_sub_0, 0, 3);
    Light so_index_2 = lights[so_clamp_1];
    vec3 so_select_7 = mix(vec3(0.0, 0.0, 0.0), so_index_2.color, bvec3(so_index_2.on));
    vec3 so_add_3 = so_select_7 + so_index_2.position * gains[clamp(so_sub_0 + 1, 0, 3)] + key.color;
    int so_clamp_4 = clamp(so_sub_0, 0, 2);
    float so_make_array_5[4] = float[4](quad_uv.x, quad_uv.y, 0.5, 0.25);
    float so_set_index_6[4] = so_make_array_5;
    so_set_index_6[so_clamp_1] = 2.0;
    float so_add_8 = falloff.weights[so_clamp_4] + float(falloff.steps);
    float so_select_9 = mix(so_add_8, so_set_index_6[clamp(so_sub_0 + 2, 0, 3)], masks[so_clamp_4]);
    float so_add_10 = so_select_9 + offsets[clamp(so_sub_0, 0, 1)].y + so_set_index_6[so_clamp_1];
    color = vec4(so_add_3.xy * quad_uv, so_add_3.z, so_add_10);
}

// main: approximately 35 instruction slots used (0 texture, 35 arithmetic), 11 temporaries
