#version 330 core
// logic, scene default: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform bool enabled;
layout(location = 0) out vec4 color;

void main()
{
    int so_sub_0 = int(quad_uv.x * 20.0) - 10;
    int so_to_int_1 = int(quad_uv.y * 9.0);
    bvec3 so_gt_2 = greaterThan(ivec3(so_sub_0, so_to_int_1, 2), ivec3(0, 0, 0));
    bvec3 so_lt_3 = lessThan(ivec3(so_sub_0, so_to_int_1, 2), ivec3(6, 6, 6));
    bool so_and_4 = so_gt_2.x && so_lt_3.x;
    bvec3 so_not_5 = not(equal(ivec3(so_sub_0, so_to_int_1, 2), ivec3(2, 2, 2)));
    bool so_or_6 = so_and_4 || so_not_5.x;
    ivec3 so_neg_7 = -ivec3(so_sub_0, so_to_int_1, 2);
    bool so_and_8 = so_gt_2.y && so_lt_3.y;
    bool so_or_9 = so_and_8 || so_not_5.y;
    bool so_and_10 = so_gt_2.z && so_lt_3.z;
    bool so_or_11 = so_and_10 || so_not_5.z;
    bool so_or_12 = ((so_sub_0 < 3) && enabled) || ((!(so_sub_0 > 7)) != (so_sub_0 == 4));
    bvec3 so_ne_13 = notEqual(bvec3(so_and_4, so_and_8, so_and_10), bvec3(so_or_6, so_or_9, so_or_11));
    float so_add_14 = mix(0.0, 1.0, so_or_12) + float(so_ne_13.x);
    int so_select_15 = so_or_9 ? so_to_int_1 : so_neg_7.y;
    int so_select_16 = so_or_6 ? so_sub_0 : so_neg_7.x;
    vec3 so_mul_17 = vec3(ivec3(so_select_16, so_select_15, so_or_11 ? 2 : so_neg_7.z)) * 0.1;
    bvec3 so_construct_18 = bvec3(so_and_4, so_and_8, so_and_10);
    color = vec4(so_mul_17 + vec3(so_or_12 ? so_construct_18 : bvec3(so_or_6, so_or_9, so_or_11)), so_add_14);
}

// main: approximately 35 instruction slots used (0 texture, 35 arithmetic), 19 temporaries
