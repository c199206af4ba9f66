// nested, scene plain: WGSL, written by shadeonce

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

fn smear(coord: vec2<f32>) -> vec3<f32> {
    var total: vec3<f32> = vec3<f32>(0.0, 0.0, 0.0);
    var scale: f32 = 1.0;
    for (var i: i32 = 0; i < 3; i++) {
        let so_sample_lod_0 = textureSampleLevel(detail_map, so_sampler_detail_map, coord * scale, 0.0);
        var so_cond_0: vec3<f32>;
        if (so_sample_lod_0.x > so_fragment_uniforms.edge) {
            so_cond_0 = total + so_sample_lod_0.xyz;
        } else {
            so_cond_0 = total * 0.5;
        }
        total = so_cond_0;
        scale = scale * 1.5;
    }
    return total;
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
    var depth: f32 = 0.0;
    while (true) {
        let so_add_1 = so_in.quad_uv + vec2<f32>(depth, depth);
        let probe = textureSampleLevel(detail_map, so_sampler_detail_map, so_add_1, 0.0).y * 2.0;
        if (!(probe > depth + so_fragment_uniforms.edge)) {
            break;
        }
        depth = depth + 0.25;
    }
    so_out.color = vec4<f32>(smear(so_in.quad_uv) + smear(so_in.quad_uv.yx), depth);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 18 instruction slots used (2 texture, 16 arithmetic), 7 temporaries
