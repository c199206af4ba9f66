// loops, scene plain: WGSL, written by shadeonce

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
    var total: vec3<f32> = vec3<f32>(0.0, 0.0, 0.0);
    var scale: f32 = 1.0;
    for (var i: i32 = 0; i < 4; i++) {
        total = total + textureSampleLevel(detail_map, so_sampler_detail_map, so_in.quad_uv * scale, 0.0).xyz * scale;
        scale = scale * 0.5;
    }
    var depth: f32 = 0.0;
    var height: f32 = 1.0;
    while (depth < height) {
        let so_add_0 = so_in.quad_uv.x + depth;
        let so_construct_1 = vec2<f32>(so_add_0, so_in.quad_uv.y);
        let so_sample_lod_2 = textureSampleLevel(detail_map, so_sampler_detail_map, so_construct_1, 0.0);
        let height_next = so_sample_lod_2.x * so_fragment_uniforms.edge;
        depth = depth + 0.125;
        height = height_next;
    }
    so_out.color = vec4<f32>(total * 0.5, depth + height);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// fs_main: approximately 14 instruction slots used (2 texture, 12 arithmetic), 8 temporaries
