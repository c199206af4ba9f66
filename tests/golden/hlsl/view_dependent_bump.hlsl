// view_dependent_bump, scene default: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 model : packoffset(c0);
    column_major float3x3 normal_matrix : packoffset(c4);
    column_major float4x4 view_proj : packoffset(c7);
    float3 eye_pos : packoffset(c11.x);
    float4 light_pos : packoffset(c12.x);
};

cbuffer so_FragmentUniforms : register(b1)
{
    float strength : packoffset(c0.x);
    float3 ambient : packoffset(c1.x);
    float3 light_color : packoffset(c2.x);
};

Texture2D normal_map : register(t0);
SamplerState so_sampler_normal_map : register(s0);
Texture2D albedo_map : register(t1);
SamplerState so_sampler_albedo_map : register(s1);

struct so_VertexInput
{
    float3 position : POSITION;
    float3 normal : NORMAL;
    float4 tangent : TANGENT;
    float2 uv : TEXCOORD0;
};

struct so_Varyings
{
    float4 so_position : SV_Position;
    float2 uv : TEXCOORD0;
    float3 view_ts : TEXCOORD1;
    float3 light_ts : TEXCOORD2;
};

struct so_FragmentOutput
{
    float4 color : SV_Target0;
};

so_Varyings vs_main(so_VertexInput so_in)
{
    so_Varyings so_out;
    float4 world = mul(model, float4(so_in.position, 1.0));
    float3 tangent_ws = normalize(mul(model, float4(so_in.tangent.xyz, 0.0)).xyz);
    float3 to_eye = eye_pos - world.xyz;
    float3 normal_ws = normalize(mul(normal_matrix, so_in.normal));
    float3 bitangent_ws = cross(normal_ws, tangent_ws) * so_in.tangent.w;
    float3 to_light = light_pos.xyz - world.xyz;
    so_out.so_position = mul(view_proj, world);
    so_out.uv = so_in.uv;
    so_out.view_ts = float3(dot(tangent_ws, to_eye), dot(bitangent_ws, to_eye), dot(normal_ws, to_eye));
    so_out.light_ts = float3(dot(tangent_ws, to_light), dot(bitangent_ws, to_light), dot(normal_ws, to_light));
    return so_out;
}

so_FragmentOutput ps_main(so_Varyings so_in)
{
    so_FragmentOutput so_out;
    float4 albedo = albedo_map.Sample(so_sampler_albedo_map, so_in.uv);
    float3 n = normal_map.Sample(so_sampler_normal_map, so_in.uv).xyz * 2.0 - 1.0;
    float so_dot_9 = dot(so_in.light_ts, so_in.light_ts);
    float2 so_max_2 = max(float2(dot(so_in.view_ts, so_in.view_ts), so_dot_9), (float2)1.1754943508222875e-38);
    float3 view = so_in.view_ts * rsqrt(so_max_2.x);
    float scale = 1.0 - abs(view.z);
    float3 light = so_in.light_ts * rsqrt(so_max_2.y);
    float2 so_add_6 = n.xy + strength * scale * light.xy * dot(view, light);
    float so_max_10 = max(dot(float3(so_add_6, n.z), float3(so_add_6, n.z)), 1.1754943508222875e-38);
    float3 perturbed_normal = float3(so_add_6, n.z) * rsqrt(so_max_10);
    float diffuse = saturate(dot(perturbed_normal, light));
    so_out.color = float4(albedo.xyz * (ambient + light_color * diffuse), albedo.w);
    return so_out;
}

// vs_main: approximately 16 instruction slots used (0 texture, 16 arithmetic), 6 temporaries
// ps_main: approximately 27 instruction slots used (2 texture, 25 arithmetic), 11 temporaries
