// aggregates, scene default: WGSL, written by shadeonce

struct Light {
    @align(16) position: vec3<f32>,
    color: vec3<f32>,
    on: bool,
}

struct Falloff {
    @align(16) weights: array<f32, 3>,
    steps: i32,
}

struct so_uniform_Light {
    @align(16) position: vec3<f32>,
    color: vec3<f32>,
    on: u32,
}

struct so_uniform_Falloff {
    @align(16) weights: array<vec4<f32>, 3>,
    steps: i32,
}

struct so_FragmentUniforms {
    lights: array<so_uniform_Light, 4>,
    gains: array<vec4<f32>, 4>,
    masks: array<vec4<u32>, 3>,
    offsets: array<vec4<f32>, 2>,
    falloff: so_uniform_Falloff,
    key: so_uniform_Light,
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
    let so_sub_0 = i32(so_in.quad_uv.x * 6.0) - 1;
    let so_clamp_1 = clamp(so_sub_0, 0, 3);
    let so_index_2 = Light(so_fragment_uniforms.lights[so_clamp_1].position, so_fragment_uniforms.lights[so_clamp_1].color, (so_fragment_uniforms.lights[so_clamp_1].on != 0u));
    let so_select_7 = select(vec3<f32>(0.0, 0.0, 0.0), so_index_2.color, vec3<bool>(so_index_2.on));
    let so_mul_8 = so_index_2.position * so_fragment_uniforms.gains[clamp(so_sub_0 + 1, 0, 3)].x;
    let so_add_3 = so_select_7 + so_mul_8 + so_fragment_uniforms.key.color;
    let so_clamp_4 = clamp(so_sub_0, 0, 2);
    var so_make_array_5 = array<f32, 4>(so_in.quad_uv.x, so_in.quad_uv.y, 0.5, 0.25);
    var so_set_index_6 = so_make_array_5;
    so_set_index_6[so_clamp_1] = 2.0;
    let so_index_9 = so_fragment_uniforms.offsets[clamp(so_sub_0, 0, 1)].xy;
    let so_index_10 = so_fragment_uniforms.falloff.weights[so_clamp_4].x;
    let so_add_11 = so_index_10 + f32(so_fragment_uniforms.falloff.steps);
    let so_index_12 = so_fragment_uniforms.masks[so_clamp_4].x != 0u;
    let so_select_13 = select(so_add_11, so_set_index_6[clamp(so_sub_0 + 2, 0, 3)], so_index_12);
    let so_add_14 = so_select_13 + so_index_9.y + so_set_index_6[so_clamp_1];
    so_out.color = vec4<f32>(so_add_3.xy * so_in.quad_uv, so_add_3.z, so_add_14);
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// fs_main: approximately 35 instruction slots used (0 texture, 35 arithmetic), 15 temporaries
