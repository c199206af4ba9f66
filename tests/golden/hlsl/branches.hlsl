// branches, scene plain: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 clip_from_quad : packoffset(c0);
};

cbuffer so_FragmentUniforms : register(b1)
{
    float edge : packoffset(c0.x);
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
    float3 tint;
    float so_cond_1;
    if (so_in.quad_uv.x > edge) {
        float3 so_sub_1 = so_sample_0.xyz * 2.0 - 1.0;
        tint = so_sub_1 * rsqrt(max(dot(so_sub_1, so_sub_1), 1.1754943508222875e-38)) * so_sample_0.w;
        so_cond_1 = so_sample_0.w + 0.5;
    } else {
        tint = so_sample_0.zyx * edge;
        so_cond_1 = so_sample_0.w * 2.0;
    }
    if (so_cond_1 < 0.6) {
        discard;
    }
    so_out.color = float4(tint * so_cond_1, 1.0);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 16 instruction slots used (1 texture, 15 arithmetic), 4 temporaries
