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
    so_out.color = (textureSample(flat_map, so_sampler_flat_map, so_in.coord.xy, vec2<i32>(1, -1)) + textureSample(sky_map, so_sampler_sky_map, so_in.coord.xyz * 2.0 - 1.0) + textureSampleLevel(volume_map, so_sampler_volume_map, so_in.coord.xyz, so_in.coord.w) + textureSampleGrad(layer_map, so_sampler_layer_map, vec3<f32>(so_in.coord.xy, 1.0).xy, i32(floor(vec3<f32>(so_in.coord.xy, 1.0).z + 0.5)), vec2<f32>(so_in.coord.w, 0.0), vec2<f32>(0.0, so_in.coord.w))) * select(select(select(select(textureSampleCompare(depth_map, so_sampler_depth_map, so_in.coord.xyz.xy, so_in.coord.xyz.z), so_select_0, so_in.coord.xyz.x >= 1.0), so_select_0, so_in.coord.xyz.x < 0.0), so_select_0, so_in.coord.xyz.y >= 1.0), so_select_0, so_in.coord.xyz.y < 0.0);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 21 instruction slots used (5 texture, 16 arithmetic), 1 temporaries
