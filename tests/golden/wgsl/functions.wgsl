// functions, scene plain: WGSL, written by shadeonce

struct so_VertexUniforms {
    clip_from_quad: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

struct so_FragmentUniforms {
    key_light: vec3<f32>,
    fill_light: vec3<f32>,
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

fn lambert(normal: vec3<f32>, light: vec3<f32>) -> f32 {
    return max(dot(normal, light), 0.0);
}

fn shade(normal: vec3<f32>, light: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    return albedo * lambert(normal * inverseSqrt(max(dot(normal, normal), 1.1754943508222875e-38)), light);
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
    let so_sample_0 = textureSample(detail_map, so_sampler_detail_map, so_in.quad_uv);
    let so_construct_1 = vec3<f32>(so_in.quad_uv.yx, 1.0);
    let so_mul_2 = shade(so_construct_1, so_fragment_uniforms.fill_light, so_sample_0.xyz) * 0.25;
    let so_construct_3 = vec3<f32>(so_in.quad_uv, 1.0);
    so_out.color = vec4<f32>(shade(so_construct_3, so_fragment_uniforms.key_light, so_sample_0.xyz) + so_mul_2, 1.0);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 13 instruction slots used (1 texture, 12 arithmetic), 4 temporaries
