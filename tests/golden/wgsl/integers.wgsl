// integers, scene default: WGSL, written by shadeonce

struct so_FragmentUniforms {
    count: i32,
    mask: u32,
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
    let so_sub_0 = i32(so_in.quad_uv.x * 100.0) - 50;
    let so_sub_1 = i32(so_in.quad_uv.y * 37.0) - 11;
    let so_to_uint_2 = vec2<u32>(abs(so_in.quad_uv) * 1000.0);
    let so_and_3 = so_fragment_uniforms.mask & 31u;
    let so_max_6 = max(so_to_uint_2, vec2<u32>(so_fragment_uniforms.mask, so_fragment_uniforms.mask));
    let so_add_7 = so_to_uint_2 / vec2<u32>(7u, 7u) + so_to_uint_2 % vec2<u32>(3u, 3u);
    let so_shl_8 = so_to_uint_2 << vec2<u32>(so_and_3, so_and_3);
    let so_add_4 = so_add_7 + (so_to_uint_2 >> vec2<u32>(1u, 1u)) + so_shl_8 + so_max_6;
    let so_add_9 = so_sub_0 / 7 + so_sub_0 % 5 + so_sub_1 % so_fragment_uniforms.count;
    let so_add_10 = so_add_9 - (so_sub_0 << 2u) + (so_sub_1 >> 1u) + (so_sub_0 & so_sub_1);
    let so_add_5 = so_add_10 + (so_sub_0 | 3) + (so_sub_0 ^ so_sub_1) + ~so_sub_0;
    let so_min_11 = min(vec3<i32>(so_sub_0, so_sub_1, so_fragment_uniforms.count), vec3<i32>(3, 3, 3));
    let so_add_12 = abs(vec3<i32>(so_sub_0, so_sub_1, so_fragment_uniforms.count)) + so_min_11;
    let so_sign_13 = sign(vec3<i32>(so_sub_0, so_sub_1, so_fragment_uniforms.count));
    let so_add_14 = f32(so_add_5) * 0.001 + f32(bool(so_add_5));
    let so_mul_15 = f32(so_add_4.x + so_add_4.y) * 0.001;
    let so_construct_16 = vec3<i32>(so_sub_0, so_sub_1, so_fragment_uniforms.count);
    let so_add_17 = so_add_12 + clamp(so_construct_16, vec3<i32>(-2), vec3<i32>(5)) + so_sign_13;
    so_out.color = vec4<f32>(vec3<f32>(so_add_17) * 0.01 + so_mul_15, so_add_14);
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// fs_main: approximately 54 instruction slots used (0 texture, 54 arithmetic), 18 temporaries
