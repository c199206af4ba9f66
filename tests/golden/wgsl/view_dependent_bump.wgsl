// view_dependent_bump, scene default: WGSL, written by shadeonce

struct so_VertexUniforms {
    model: mat4x4<f32>,
    normal_matrix: mat3x3<f32>,
    view_proj: mat4x4<f32>,
    eye_pos: vec3<f32>,
    light_pos: vec4<f32>,
}

@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;

struct so_FragmentUniforms {
    strength: f32,
    ambient: vec3<f32>,
    light_color: vec3<f32>,
}

@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;

@group(0) @binding(2) var normal_map: texture_2d<f32>;
@group(0) @binding(3) var so_sampler_normal_map: sampler;
@group(0) @binding(4) var albedo_map: texture_2d<f32>;
@group(0) @binding(5) var so_sampler_albedo_map: sampler;

struct so_VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
}

struct so_Varyings {
    @builtin(position) so_position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) view_ts: vec3<f32>,
    @location(2) light_ts: vec3<f32>,
}

struct so_FragmentOutput {
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_main(so_in: so_VertexInput) -> so_Varyings {
    var so_out: so_Varyings;
    let world = so_vertex_uniforms.model * vec4<f32>(so_in.position, 1.0);
    let tangent_ws = normalize((so_vertex_uniforms.model * vec4<f32>(so_in.tangent.xyz, 0.0)).xyz);
    let to_eye = so_vertex_uniforms.eye_pos - world.xyz;
    let normal_ws = normalize(so_vertex_uniforms.normal_matrix * so_in.normal);
    let bitangent_ws = cross(normal_ws, tangent_ws) * so_in.tangent.w;
    let to_light = so_vertex_uniforms.light_pos.xyz - world.xyz;
    so_out.so_position = so_vertex_uniforms.view_proj * world;
    so_out.uv = so_in.uv;
    so_out.view_ts = vec3<f32>(dot(tangent_ws, to_eye), dot(bitangent_ws, to_eye), dot(normal_ws, to_eye));
    so_out.light_ts = vec3<f32>(dot(tangent_ws, to_light), dot(bitangent_ws, to_light), dot(normal_ws, to_light));
    return so_out;
}

@fragment
fn fs_main(so_in: so_Varyings) -> so_FragmentOutput {
    var so_out: so_FragmentOutput;
    let albedo = textureSample(albedo_map, so_sampler_albedo_map, so_in.uv);
    let n = textureSample(normal_map, so_sampler_normal_map, so_in.uv).xyz * 2.0 - 1.0;
    let so_dot_9 = dot(so_in.light_ts, so_in.light_ts);
    let so_max_2 = max(vec2<f32>(dot(so_in.view_ts, so_in.view_ts), so_dot_9), vec2<f32>(1.1754943508222875e-38));
    let view = so_in.view_ts * inverseSqrt(so_max_2.x);
    let scale = 1.0 - abs(view.z);
    let light = so_in.light_ts * inverseSqrt(so_max_2.y);
    let so_add_6 = n.xy + so_fragment_uniforms.strength * scale * light.xy * dot(view, light);
    let so_max_10 = max(dot(vec3<f32>(so_add_6, n.z), vec3<f32>(so_add_6, n.z)), 1.1754943508222875e-38);
    let perturbed_normal = vec3<f32>(so_add_6, n.z) * inverseSqrt(so_max_10);
    let diffuse = saturate(dot(perturbed_normal, light));
    let so_add_11 = so_fragment_uniforms.ambient + so_fragment_uniforms.light_color * diffuse;
    so_out.color = vec4<f32>(albedo.xyz * so_add_11, albedo.w);
    return so_out;
}

// vs_main: approximately 16 instruction slots used (0 texture, 16 arithmetic), 6 temporaries
// fs_main: approximately 27 instruction slots used (2 texture, 25 arithmetic), 12 temporaries
