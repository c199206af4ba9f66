// builtins, scene no_preshade: WGSL, written by shadeonce

struct so_VertexUniforms {
    clip_from_quad: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

struct so_FragmentUniforms {
    period: f32,
    spread: vec3<f32>,
    frame: mat4x4<f32>,
    tilt: mat4x4<f32>,
}

@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;

struct so_VertexInput {
    @location(0) corner: vec2<f32>,
}

struct so_Varyings {
    @builtin(position) so_position: vec4<f32>,
    @location(0) wave: vec3<f32>,
    @location(1) shear: vec4<f32>,
}

struct so_FragmentOutput {
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_main(so_in: so_VertexInput) -> so_Varyings {
    var so_out: so_Varyings;
    so_out.so_position = so_vertex_uniforms.clip_from_quad * vec4<f32>(so_in.corner, vec2<f32>(0.0, 1.0));
    so_out.wave = vec3<f32>(so_in.corner * 0.5, 0.25);
    so_out.shear = vec4<f32>(so_in.corner * 0.125, vec2<f32>(0.0625, -0.125));
    return so_out;
}

@fragment
fn fs_main(so_in: so_Varyings) -> so_FragmentOutput {
    var so_out: so_FragmentOutput;
    let so_mul_0 = so_fragment_uniforms.spread * so_in.wave;
    let so_mul_1 = so_mul_0 * 5.0;
    let so_neg_2 = -so_fragment_uniforms.period;
    let so_columns_3 = mat4x4<f32>(vec4<f32>(1.0, so_in.shear.x, 0.0, so_in.shear.y), vec4<f32>(so_in.shear.z, 1.0, so_in.shear.w, 0.0), vec4<f32>(0.0, so_in.shear.y, 1.0, so_in.shear.x), vec4<f32>(so_in.shear.w, 0.0, so_in.shear.z, 1.0));
    let so_matmul_4 = so_columns_3 * so_fragment_uniforms.frame;
    let so_column_5 = so_matmul_4[1];
    let so_column_6 = so_matmul_4[2];
    let so_column_7 = so_matmul_4[3];
    let so_sub_8 = so_column_6.xyz * so_column_7.w - so_column_7.xyz * so_column_6.w;
    let so_column_9 = so_matmul_4[0];
    let so_cross_10 = cross(so_column_9.xyz, so_column_5.xyz);
    let so_cross_11 = cross(so_column_6.xyz, so_column_7.xyz);
    let so_sub_12 = so_column_9.xyz * so_column_5.w - so_column_5.xyz * so_column_9.w;
    let so_div_13 = 1.0 / (dot(so_cross_10, so_sub_8) + dot(so_cross_11, so_sub_12));
    let so_mul_14 = so_sub_8 * so_div_13;
    let so_mul_15 = so_cross_11 * so_div_13;
    let so_mul_16 = so_sub_12 * so_div_13;
    let so_mul_17 = so_cross_10 * so_div_13;
    let so_cross_18 = cross(vec3<f32>(1.0, so_in.shear.xy), vec3<f32>(so_in.shear.z, vec2<f32>(1.0, 0.0)));
    let so_div_19 = 1.0 / dot(so_cross_18, vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0)));
    so_out.color = vec4<f32>(exp(so_in.wave) + log(so_in.wave * so_in.wave + 0.5) + tan(so_in.wave * 1.2) * 0.25 + (so_mul_1 - so_fragment_uniforms.period * floor(so_mul_1 / so_fragment_uniforms.period) + (so_fragment_uniforms.spread - so_neg_2 * floor(so_fragment_uniforms.spread / so_neg_2)) * 0.125) * 0.5 + fma(so_in.wave, so_fragment_uniforms.spread, vec3<f32>(0.5, -0.25, 1.0)) * 0.125 + (trunc(so_mul_0) + round(so_fragment_uniforms.spread * 1.3) - ceil(so_mul_0 * 0.7)) * 0.0625 + ((transpose(mat4x4<f32>(vec4<f32>(cross(so_column_5.xyz, so_mul_14) + so_mul_15 * so_column_5.w, -dot(so_column_5.xyz, so_mul_15)), vec4<f32>(cross(so_mul_14, so_column_9.xyz) - so_mul_15 * so_column_9.w, dot(so_column_9.xyz, so_mul_15)), vec4<f32>(cross(so_column_7.xyz, so_mul_16) + so_mul_17 * so_column_7.w, -dot(so_column_7.xyz, so_mul_17)), vec4<f32>(cross(so_mul_16, so_column_6.xyz) - so_mul_17 * so_column_6.w, dot(so_column_6.xyz, so_mul_17)))) * vec4<f32>(so_in.wave, 1.0)).xyz * 0.25 + ((mat3x3<f32>(so_fragment_uniforms.tilt[0].xyz, so_fragment_uniforms.tilt[1].xyz, so_fragment_uniforms.tilt[2].xyz) * so_in.wave) + (transpose(mat3x3<f32>(so_fragment_uniforms.frame[0].xyz, so_fragment_uniforms.frame[1].xyz, so_fragment_uniforms.frame[2].xyz)) * so_in.wave)) * 0.125 + ((transpose(mat3x3<f32>(cross(vec3<f32>(so_in.shear.z, vec2<f32>(1.0, 0.0)), vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0))) * so_div_19, cross(vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0)), vec3<f32>(1.0, so_in.shear.xy)) * so_div_19, so_cross_18 * so_div_19)) * so_in.wave) * determinant(mat3x3<f32>(vec3<f32>(1.0, so_in.shear.xy), vec3<f32>(so_in.shear.z, vec2<f32>(1.0, 0.0)), vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0)))) + determinant(so_columns_3) * 0.5) + ((mat3x3<f32>(so_in.wave * 0.5, so_in.wave * 1.0, so_in.wave * (-1.0)) * so_in.wave) + (mat4x4<f32>(so_in.shear * vec4<f32>(so_in.wave, 1.0).x, so_in.shear * vec4<f32>(so_in.wave, 1.0).y, so_in.shear * vec4<f32>(so_in.wave, 1.0).z, so_in.shear * vec4<f32>(so_in.wave, 1.0).w) * so_in.shear).xyz) + ((so_fragment_uniforms.frame * so_fragment_uniforms.tilt) * vec4<f32>(so_in.wave, 1.0)).xyz * 0.125) + (asin(so_in.wave * 0.9) + acos(so_in.wave.zxy * 0.8) * 0.5 + atan(so_in.wave * 3.0) + atan2(so_in.wave.yzx, so_in.wave + 1.5)) * 0.25, dot(so_in.wave, so_in.wave));
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 143 instruction slots used (0 texture, 143 arithmetic), 20 temporaries
