// loops, scene plain: HLSL, Shader Model 5 style, written by shadeonce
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
    float3 total = float3(0.0, 0.0, 0.0);
    float scale = 1.0;
    for (int i = 0; i < 4; ++i) {
        total = total + detail_map.SampleLevel(so_sampler_detail_map, so_in.quad_uv * scale, 0.0).xyz * scale;
        scale = scale * 0.5;
    }
    float depth = 0.0;
    float height = 1.0;
    while (depth < height) {
        float so_add_0 = so_in.quad_uv.x + depth;
        float2 so_construct_1 = float2(so_add_0, so_in.quad_uv.y);
        float height_next = detail_map.SampleLevel(so_sampler_detail_map, so_construct_1, 0.0).x * edge;
        depth = depth + 0.125;
        height = height_next;
    }
    so_out.color = float4(total * 0.5, depth + height);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 14 instruction slots used (2 texture, 12 arithmetic), 7 temporaries
