// functions, scene plain: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 clip_from_quad : packoffset(c0);
};

cbuffer so_FragmentUniforms : register(b1)
{
    float3 key_light : packoffset(c0.x);
    float3 fill_light : packoffset(c1.x);
};

Texture2D detail_map : register(t0);
SamplerState so_sampler_detail_map : register(s0);

struct so_VertexInput
{
    float2 corner : TEXCOORD0;
};

struct so_Varyings
{
    float4 so_position : SV_Position;
    float2 quad_uv : TEXCOORD0;
};

struct so_FragmentOutput
{
    float4 color : SV_Target0;
};

float lambert(float3 normal, float3 light)
{
    return max(dot(normal, light), 0.0);
}

float3 shade(float3 normal, float3 light, float3 albedo)
{
    return albedo * lambert(normal * rsqrt(max(dot(normal, normal), 1.1754943508222875e-38)), light);
}

so_Varyings vs_main(so_VertexInput so_in)
{
    so_Varyings so_out;
    so_out.so_position = mul(clip_from_quad, float4(so_in.corner, float2(0.0, 1.0)));
    so_out.quad_uv = so_in.corner * 0.5 + 0.5;
    return so_out;
}

so_FragmentOutput ps_main(so_Varyings so_in)
{
    so_FragmentOutput so_out;
    float4 so_sample_0 = detail_map.Sample(so_sampler_detail_map, so_in.quad_uv);
    float3 so_mul_1 = shade(float3(so_in.quad_uv.yx, 1.0), fill_light, so_sample_0.xyz) * 0.25;
    so_out.color = float4(shade(float3(so_in.quad_uv, 1.0), key_light, so_sample_0.xyz) + so_mul_1, 1.0);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 13 instruction slots used (1 texture, 12 arithmetic), 2 temporaries
