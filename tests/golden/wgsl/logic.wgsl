// logic, scene default: WGSL, written by shadeonce

struct so_FragmentUniforms {
    enabled: u32,
}

@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;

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
    so_out.so_position = vec4<f32>(so_in.corner, vec2<f32>(0.0, 1.0));
    so_out.quad_uv = so_in.corner * 0.5 + 0.5;
    return so_out;
}

@fragment
fn fs_main(so_in: so_Varyings) -> so_FragmentOutput {
    var so_out: so_FragmentOutput;
    let so_sub_0 = i32(so_in.quad_uv.x * 20.0) - 10;
    let so_to_int_1 = i32(so_in.quad_uv.y * 9.0);
    let so_gt_5 = vec3<i32>(so_sub_0, so_to_int_1, 2) > vec3<i32>(0, 0, 0);
    let so_and_2 = so_gt_5 & (vec3<i32>(so_sub_0, so_to_int_1, 2) < vec3<i32>(6, 6, 6));
    let so_or_3 = so_and_2 | (!(vec3<i32>(so_sub_0, so_to_int_1, 2) == vec3<i32>(2, 2, 2)));
    let so_or_4 = ((so_sub_0 < 3) & (so_fragment_uniforms.enabled != 0u)) | ((!(so_sub_0 > 7)) != (so_sub_0 == 4));
    let so_to_float_6 = vec3<f32>(select(so_or_3, so_and_2, vec3<bool>(so_or_4)));
    let so_add_7 = select(0.0, 1.0, so_or_4) + f32((so_and_2 != so_or_3).x);
    let so_neg_8 = -vec3<i32>(so_sub_0, so_to_int_1, 2);
    let so_mul_9 = vec3<f32>(select(so_neg_8, vec3<i32>(so_sub_0, so_to_int_1, 2), so_or_3)) * 0.1;
    so_out.color = vec4<f32>(so_mul_9 + so_to_float_6, so_add_7);
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// fs_main: approximately 29 instruction slots used (0 texture, 29 arithmetic), 10 temporaries
