// assorted, scene plain: WGSL, written by shadeonce

struct so_VertexUniforms {
    clip_from_quad: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

struct so_FragmentUniforms {
    edge: f32,
    so_pre0: f32,
}

@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;

@group(0) @binding(2) var detail_map: texture_2d<f32>;
@group(0) @binding(3) var so_sampler_detail_map: sampler;

struct so_VertexInput {
    @location(0) corner: vec2<f32>,
}

struct so_Varyings {
    @builtin(position) so_position: vec4<f32>,
    @location(0) quad_uv: vec2<f32>,
}

struct so_FragmentOutput {
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_main(so_in: so_VertexInput) -> so_Varyings {
    var so_out: so_Varyings;
    so_out.so_position = so_vertex_uniforms.clip_from_quad * vec4<f32>(so_in.corner, vec2<f32>(0.0, 1.0));
    so_out.quad_uv = so_in.corner * 0.5 + 0.5;
    return so_out;
}

@fragment
fn fs_main(so_in: so_Varyings) -> so_FragmentOutput {
    var so_out: so_FragmentOutput;
    let so_sub_0 = dpdx(so_in.quad_uv.x) - dpdy(so_in.quad_uv.y);
    let so_sample_1 = textureSample(detail_map, so_sampler_detail_map, so_in.quad_uv);
    let so_mul_8 = so_in.quad_uv * 2.0;
    let so_sample_bias_2 = textureSampleBias(detail_map, so_sampler_detail_map, so_mul_8, so_fragment_uniforms.edge);
    let so_sample_lod_3 = textureSampleLevel(detail_map, so_sampler_detail_map, so_in.quad_uv, 1.5);
    let so_sub_4 = so_sample_1.xyz * 2.0 - 1.0;
    let so_clamp_9 = clamp(so_sample_lod_3.xyz, vec3<f32>(0.0), vec3<f32>(so_fragment_uniforms.edge));
    let so_neg_10 = -(so_sub_4 * inverseSqrt(max(dot(so_sub_4, so_sub_4), 1.1754943508222875e-38)));
    let so_saturate_11 = saturate(reflect(so_neg_10, vec3<f32>(0.0, 0.0, 1.0)).z);
    let so_pow_12 = pow(max(so_saturate_11, 1.1754943508222875e-38), so_fragment_uniforms.so_pre0);
    let so_mul_13 = smoothstep(0.2, 0.8, fract(so_in.quad_uv.x * 4.0)) * so_pow_12;
    let so_mix_14 = mix(so_sample_bias_2.xyz, so_sample_lod_3.xyz, vec3<f32>(so_mul_13));
    let so_select_5 = select(so_clamp_9, so_mix_14, so_sample_1.xyz > vec3<f32>(0.5, 0.5, 0.5));
    let so_div_15 = min(so_sample_lod_3.x, 0.5) / (so_sample_bias_2.w + 1.0);
    let so_sub_6 = step(so_fragment_uniforms.edge, so_sample_bias_2.y) - so_div_15;
    let so_max_16 = max(so_select_5, vec3<f32>(so_sub_6));
    let so_lt_17 = so_fragment_uniforms.edge < so_sub_0;
    let so_select_7 = select(so_select_5 - (so_sub_6 - so_sub_0), so_max_16, vec3<bool>(so_lt_17));
    so_out.color = vec4<f32>(so_select_7, dot(so_select_7, vec3<f32>(0.25, 0.5, 0.25)));
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 37 instruction slots used (3 texture, 34 arithmetic), 18 temporaries
