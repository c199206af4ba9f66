// nested, scene plain: HLSL, Shader Model 5 style, written by shadeonce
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

float3 smear(float2 coord)
{
    float3 total = float3(0.0, 0.0, 0.0);
    float scale = 1.0;
    for (int i = 0; i < 3; ++i) {
        float4 so_sample_lod_0 = detail_map.SampleLevel(so_sampler_detail_map, coord * scale, 0.0);
        float3 so_cond_0;
        if (so_sample_lod_0.x > edge) {
            so_cond_0 = total + so_sample_lod_0.xyz;
        } else {
            so_cond_0 = total * 0.5;
        }
        total = so_cond_0;
        scale = scale * 1.5;
    }
    return total;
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
    float depth = 0.0;
    while (true) {
        float probe = detail_map.SampleLevel(so_sampler_detail_map, so_in.quad_uv + float2(depth, depth), 0.0).y * 2.0;
        if (!(probe > depth + edge)) {
            break;
        }
        depth = depth + 0.25;
    }
    so_out.color = float4(smear(so_in.quad_uv) + smear(so_in.quad_uv.yx), depth);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 18 instruction slots used (2 texture, 16 arithmetic), 6 temporaries
