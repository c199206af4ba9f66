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
    let so_construct_20 = vec4<f32>(1.0, so_in.shear.x, 0.0, so_in.shear.y);
    let so_construct_21 = vec4<f32>(so_in.shear.z, 1.0, so_in.shear.w, 0.0);
    let so_construct_22 = vec4<f32>(0.0, so_in.shear.y, 1.0, so_in.shear.x);
    let so_construct_23 = vec4<f32>(so_in.shear.w, 0.0, so_in.shear.z, 1.0);
    let so_columns_3 = mat4x4<f32>(so_construct_20, so_construct_21, so_construct_22, so_construct_23);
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
    let so_cross_24 = cross(vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0)), vec3<f32>(1.0, so_in.shear.xy));
    let so_add_25 = exp(so_in.wave) + log(so_in.wave * so_in.wave + 0.5) + tan(so_in.wave * 1.2) * 0.25;
    let so_matmul_26 = mat3x3<f32>(so_in.wave * 0.5, so_in.wave * 1.0, so_in.wave * (-1.0)) * so_in.wave;
    let so_add_27 = asin(so_in.wave * 0.9) + acos(so_in.wave.zxy * 0.8) * 0.5 + atan(so_in.wave * 3.0);
    let so_sub_28 = trunc(so_mul_0) + round(so_fragment_uniforms.spread * 1.3) - ceil(so_mul_0 * 0.7);
    let so_mul_29 = fma(so_in.wave, so_fragment_uniforms.spread, vec3<f32>(0.5, -0.25, 1.0)) * 0.125;
    let so_mul_30 = so_fragment_uniforms.period * floor(so_mul_1 / so_fragment_uniforms.period);
    let so_add_31 = cross(so_column_5.xyz, so_mul_14) + so_mul_15 * so_column_5.w;
    let so_sub_32 = cross(so_mul_14, so_column_9.xyz) - so_mul_15 * so_column_9.w;
    let so_add_33 = cross(so_column_7.xyz, so_mul_16) + so_mul_17 * so_column_7.w;
    let so_sub_34 = cross(so_mul_16, so_column_6.xyz) - so_mul_17 * so_column_6.w;
    let so_mul_35 = (so_add_27 + atan2(so_in.wave.yzx, so_in.wave + 1.5)) * 0.25;
    let so_matmul_36 = so_fragment_uniforms.frame * so_fragment_uniforms.tilt;
    let so_mul_37 = so_neg_2 * floor(so_fragment_uniforms.spread / so_neg_2);
    let so_mul_38 = (so_mul_1 - so_mul_30 + (so_fragment_uniforms.spread - so_mul_37) * 0.125) * 0.5;
    let so_mul_39 = (so_matmul_36 * vec4<f32>(so_in.wave, 1.0)).xyz * 0.125;
    let so_add_40 = so_add_25 + so_mul_38 + so_mul_29 + so_sub_28 * 0.0625;
    let so_mul_41 = so_in.shear * vec4<f32>(so_in.wave, 1.0).x;
    let so_mul_42 = so_in.shear * vec4<f32>(so_in.wave, 1.0).y;
    let so_mul_43 = so_in.shear * vec4<f32>(so_in.wave, 1.0).z;
    let so_mul_44 = so_in.shear * vec4<f32>(so_in.wave, 1.0).w;
    let so_matmul_45 = mat4x4<f32>(so_mul_41, so_mul_42, so_mul_43, so_mul_44) * so_in.shear;
    let so_neg_46 = -dot(so_column_5.xyz, so_mul_15);
    let so_neg_47 = -dot(so_column_7.xyz, so_mul_17);
    let so_mul_48 = determinant(so_columns_3) * 0.5;
    let so_dot_49 = dot(so_column_9.xyz, so_mul_15);
    let so_dot_50 = dot(so_column_6.xyz, so_mul_17);
    let so_add_51 = so_matmul_26 + so_matmul_45.xyz;
    let so_column_52 = so_fragment_uniforms.frame[0];
    let so_column_53 = so_fragment_uniforms.frame[1];
    let so_columns_54 = mat3x3<f32>(so_column_52.xyz, so_column_53.xyz, so_fragment_uniforms.frame[2].xyz);
    let so_matmul_55 = transpose(so_columns_54) * so_in.wave;
    let so_column_56 = so_fragment_uniforms.tilt[0];
    let so_column_57 = so_fragment_uniforms.tilt[1];
    let so_columns_58 = mat3x3<f32>(so_column_56.xyz, so_column_57.xyz, so_fragment_uniforms.tilt[2].xyz);
    let so_mul_59 = ((so_columns_58 * so_in.wave) + so_matmul_55) * 0.125;
    let so_dot_60 = dot(so_in.wave, so_in.wave);
    let so_mul_61 = so_cross_24 * so_div_19;
    let so_mul_62 = so_cross_18 * so_div_19;
    let so_construct_63 = vec3<f32>(so_in.shear.z, vec2<f32>(1.0, 0.0));
    let so_mul_64 = cross(so_construct_63, vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0))) * so_div_19;
    let so_matmul_65 = transpose(mat3x3<f32>(so_mul_64, so_mul_61, so_mul_62)) * so_in.wave;
    let so_construct_66 = vec3<f32>(so_in.shear.w, vec2<f32>(0.0, 1.0));
    let so_columns_67 = mat3x3<f32>(vec3<f32>(1.0, so_in.shear.xy), so_construct_63, so_construct_66);
    let so_add_68 = so_matmul_65 * determinant(so_columns_67) + so_mul_48;
    let so_construct_69 = vec4<f32>(so_add_31, so_neg_46);
    let so_construct_70 = vec4<f32>(so_sub_32, so_dot_49);
    let so_construct_71 = vec4<f32>(so_add_33, so_neg_47);
    let so_construct_72 = vec4<f32>(so_sub_34, so_dot_50);
    let so_construct_73 = vec4<f32>(so_in.wave, 1.0);
    let so_rows_82 = transpose(mat4x4<f32>(so_construct_69, so_construct_70, so_construct_71, so_construct_72));
    let so_matmul_81 = so_rows_82 * so_construct_73;
    let so_mul_80 = so_matmul_81.xyz * 0.25;
    let so_add_79 = so_mul_80 + so_mul_59;
    let so_add_78 = so_add_79 + so_add_68;
    let so_add_77 = so_add_78 + so_add_51;
    let so_add_76 = so_add_77 + so_mul_39;
    let so_add_75 = so_add_40 + so_add_76;
    let so_add_74 = so_add_75 + so_mul_35;
    so_out.color = vec4<f32>(so_add_74, so_dot_60);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 143 instruction slots used (0 texture, 143 arithmetic), 83 temporaries
