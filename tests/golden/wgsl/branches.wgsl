// branches, scene plain: WGSL, written by shadeonce

struct so_VertexUniforms {
    clip_from_quad: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

struct so_FragmentUniforms {
    edge: f32,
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
    let so_sample_0 = textureSample(detail_map, so_sampler_detail_map, so_in.quad_uv);
    var tint: vec3<f32>;
    var so_cond_1: f32;
    if (so_in.quad_uv.x > so_fragment_uniforms.edge) {
        let so_sub_1 = so_sample_0.xyz * 2.0 - 1.0;
        tint = so_sub_1 * inverseSqrt(max(dot(so_sub_1, so_sub_1), 1.1754943508222875e-38)) * so_sample_0.w;
        so_cond_1 = so_sample_0.w + 0.5;
    } else {
        tint = so_sample_0.zyx * so_fragment_uniforms.edge;
        so_cond_1 = so_sample_0.w * 2.0;
    }
    if (so_cond_1 < 0.6) {
        discard;
    }
    so_out.color = vec4<f32>(tint * so_cond_1, 1.0);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 16 instruction slots used (1 texture, 15 arithmetic), 4 temporaries
