// every_kind, scene default: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 clip_from_quad : packoffset(c0);
};

Texture2D flat_map : register(t0);
SamplerState so_sampler_flat_map : register(s0);
TextureCube sky_map : register(t1);
SamplerState so_sampler_sky_map : register(s1);
Texture3D volume_map : register(t2);
SamplerState so_sampler_volume_map : register(s2);
Texture2DArray layer_map : register(t3);
SamplerState so_sampler_layer_map : register(s3);
Texture2D<float> depth_map : register(t4);
SamplerComparisonState so_sampler_depth_map : register(s4);

struct so_VertexInput
{
    float2 corner : TEXCOORD0;
};

struct so_Varyings
{
    float4 so_position : SV_Position;
    float4 coord : TEXCOORD0;
};

struct so_FragmentOutput
{
    float4 color : SV_Target0;
};

so_Varyings vs_main(so_VertexInput so_in)
{
    so_Varyings so_out;
    so_out.so_position = mul(clip_from_quad, float4(so_in.corner, float2(0.0, 1.0)));
    so_out.coord = float4(so_in.corner * 0.5 + 0.5, float2(0.5, 0.5));
    return so_out;
}

so_FragmentOutput ps_main(so_Varyings so_in)
{
    so_FragmentOutput so_out;
    so_out.color = (flat_map.Sample(so_sampler_flat_map, so_in.coord.xy, int2(1, -1)) + sky_map.Sample(so_sampler_sky_map, so_in.coord.xyz * 2.0 - 1.0) + volume_map.SampleLevel(so_sampler_volume_map, so_in.coord.xyz, so_in.coord.w) + layer_map.SampleGrad(so_sampler_layer_map, float3(float3(so_in.coord.xy, 1.0).xy, floor(float3(so_in.coord.xy, 1.0).z + 0.5)), float2(so_in.coord.w, 0.0), float2(0.0, so_in.coord.w))) * depth_map.SampleCmp(so_sampler_depth_map, so_in.coord.xyz.xy, so_in.coord.xyz.z);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 11 instruction slots used (5 texture, 6 arithmetic), 0 temporaries
