// every_kind, scene default: WGSL, written by shadeonce

struct so_VertexUniforms {
    clip_from_quad: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

@group(0) @binding(2) var flat_map: texture_2d<f32>;
@group(0) @binding(3) var so_sampler_flat_map: sampler;
@group(0) @binding(4) var sky_map: texture_cube<f32>;
@group(0) @binding(5) var so_sampler_sky_map: sampler;
@group(0) @binding(6) var volume_map: texture_3d<f32>;
@group(0) @binding(7) var so_sampler_volume_map: sampler;
@group(0) @binding(8) var layer_map: texture_2d_array<f32>;
@group(0) @binding(9) var so_sampler_layer_map: sampler;
@group(0) @binding(10) var depth_map: texture_depth_2d;
@group(0) @binding(11) var so_sampler_depth_map: sampler_comparison;

struct so_VertexInput {
    @location(0) corner: vec2<f32>,
}

struct so_Varyings {
    @builtin(position) so_position: vec4<f32>,
    @location(0) coord: vec4<f32>,
}

struct so_FragmentOutput {
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_main(so_in: so_VertexInput) -> so_Varyings {
    var so_out: so_Varyings;
    so_out.so_position = so_vertex_uniforms.clip_from_quad * vec4<f32>(so_in.corner, vec2<f32>(0.0, 1.0));
    so_out.coord = vec4<f32>(so_in.corner * 0.5 + 0.5, vec2<f32>(0.5, 0.5));
    return so_out;
}

@fragment
fn fs_main(so_in: so_Varyings) -> so_FragmentOutput {
    var so_out: so_FragmentOutput;
    let so_select_0 = select(0.0, 1.0, so_in.coord.xyz.z <= 1.0);
    let so_sample_1 = textureSample(flat_map, so_sampler_flat_map, so_in.coord.xy, vec2<i32>(1, -1));
    let so_sample_2 = textureSample(sky_map, so_sampler_sky_map, so_in.coord.xyz * 2.0 - 1.0);
    let so_add_3 = so_sample_1 + so_sample_2;
    let so_ge_4 = so_in.coord.xyz.x >= 1.0;
    let so_ge_5 = so_in.coord.xyz.y >= 1.0;
    let so_lt_6 = so_in.coord.xyz.x < 0.0;
    let so_lt_7 = so_in.coord.xyz.y < 0.0;
    let so_construct_8 = vec3<f32>(so_in.coord.xy, 1.0);
    let so_construct_9 = vec2<f32>(so_in.coord.w, 0.0);
    let so_construct_10 = vec2<f32>(0.0, so_in.coord.w);
    let so_sample_grad_12 = textureSampleGrad(layer_map, so_sampler_layer_map, so_construct_8.xy, i32(floor(so_construct_8.z + 0.5)), so_construct_9, so_construct_10);
    let so_add_13 = so_add_3 + textureSampleLevel(volume_map, so_sampler_volume_map, so_in.coord.xyz, so_in.coord.w);
    let so_add_11 = so_add_13 + so_sample_grad_12;
    let so_sample_18 = textureSampleCompare(depth_map, so_sampler_depth_map, so_in.coord.xyz.xy, so_in.coord.xyz.z);
    let so_select_17 = select(so_sample_18, so_select_0, so_ge_4);
    let so_select_16 = select(so_select_17, so_select_0, so_lt_6);
    let so_select_15 = select(so_select_16, so_select_0, so_ge_5);
    let so_select_14 = select(so_select_15, so_select_0, so_lt_7);
    so_out.color = so_add_11 * so_select_14;
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 21 instruction slots used (5 texture, 16 arithmetic), 19 temporaries
