// assorted, scene plain: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 clip_from_quad : packoffset(c0);
};

cbuffer so_FragmentUniforms : register(b1)
{
    float edge : packoffset(c0.x);
    float so_pre0 : packoffset(c0.y);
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
    float so_sub_0 = ddx(so_in.quad_uv.x) - ddy(so_in.quad_uv.y);
    float4 so_sample_1 = detail_map.Sample(so_sampler_detail_map, so_in.quad_uv);
    float4 so_sample_bias_2 = detail_map.SampleBias(so_sampler_detail_map, so_in.quad_uv * 2.0, edge);
    float4 so_sample_lod_3 = detail_map.SampleLevel(so_sampler_detail_map, so_in.quad_uv, 1.5);
    float3 so_sub_4 = so_sample_1.xyz * 2.0 - 1.0;
    float3 so_neg_8 = -(so_sub_4 * rsqrt(max(dot(so_sub_4, so_sub_4), 1.1754943508222875e-38)));
    float so_max_9 = max(saturate(reflect(so_neg_8, float3(0.0, 0.0, 1.0)).z), 1.1754943508222875e-38);
    float so_mul_10 = smoothstep(0.2, 0.8, frac(so_in.quad_uv.x * 4.0)) * pow(so_max_9, so_pre0);
    float3 so_mix_11 = lerp(so_sample_bias_2.xyz, so_sample_lod_3.xyz, (float3)so_mul_10);
    float3 so_clamp_12 = clamp(so_sample_lod_3.xyz, (float3)0.0, (float3)edge);
    float3 so_select_5 = so_sample_1.xyz > float3(0.5, 0.5, 0.5) ? so_mix_11 : so_clamp_12;
    float so_sub_6 = step(edge, so_sample_bias_2.y) - min(so_sample_lod_3.x, 0.5) / (so_sample_bias_2.w + 1.0);
    float3 so_sub_13 = so_select_5 - (so_sub_6 - so_sub_0);
    float3 so_select_7 = (bool3)(edge < so_sub_0) ? max(so_select_5, (float3)so_sub_6) : so_sub_13;
    so_out.color = float4(so_select_7, dot(so_select_7, float3(0.25, 0.5, 0.25)));
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 37 instruction slots used (3 texture, 34 arithmetic), 14 temporaries
