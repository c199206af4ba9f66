#version 330 core
// assorted, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform float edge;
uniform float so_pre0;
uniform sampler2D detail_map;  // texture unit 0
layout(location = 0) out vec4 color;

void main()
{
    float so_sub_0 = dFdx(quad_uv.x) - dFdy(quad_uv.y);
    vec4 so_sample_1 = texture(detail_map, quad_uv);
    vec4 so_sample_bias_2 = texture(detail_map, quad_uv * 2.0, edge);
    vec4 so_sample_lod_3 = textureLod(detail_map, quad_uv, 1.5);
    vec3 so_sub_4 = so_sample_1.xyz * 2.0 - 1.0;
    vec3 so_neg_8 = -(so_sub_4 * inversesqrt(max(dot(so_sub_4, so_sub_4), 1.1754943508222875e-38)));
    float so_saturate_9 = clamp(reflect(so_neg_8, vec3(0.0, 0.0, 1.0)).z, 0.0, 1.0);
    float so_pow_10 = pow(max(so_saturate_9, 1.1754943508222875e-38), so_pre0);
    float so_mul_11 = smoothstep(0.2, 0.8, fract(quad_uv.x * 4.0)) * so_pow_10;
    vec3 so_mix_12 = mix(so_sample_bias_2.xyz, so_sample_lod_3.xyz, vec3(so_mul_11));
    vec3 so_clamp_13 = clamp(so_sample_lod_3.xyz, vec3(0.0), vec3(edge));
    vec3 so_select_5 = mix(so_clamp_13, so_mix_12, greaterThan(so_sample_1.xyz, vec3(0.5, 0.5, 0.5)));
    float so_sub_6 = step(edge, so_sample_bias_2.y) - min(so_sample_lod_3.x, 0.5) / (so_sample_bias_2.w + 1.0);
    vec3 so_sub_14 = so_select_5 - (so_sub_6 - so_sub_0);
    vec3 so_select_7 = mix(so_sub_14, max(so_select_5, vec3(so_sub_6)), bvec3(edge < so_sub_0));
    color = vec4(so_select_7, dot(so_select_7, vec3(0.25, 0.5, 0.25)));
}

// main: approximately 37 instruction slots used (3 texture, 34 arithmetic), 15 temporaries
