// integers, scene default: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_FragmentUniforms : register(b1)
{
    int count : packoffset(c0.x);
    uint mask : packoffset(c0.y);
};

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
    so_out.so_position = float4(so_in.corner, float2(0.0, 1.0));
    so_out.quad_uv = so_in.corner * 0.5 + 0.5;
    return so_out;
}

so_FragmentOutput ps_main(so_Varyings so_in)
{
    so_FragmentOutput so_out;
    int so_sub_0 = ((int)(so_in.quad_uv.x * 100.0)) - 50;
    int so_sub_1 = ((int)(so_in.quad_uv.y * 37.0)) - 11;
    uint2 so_to_uint_2 = (uint2)(abs(so_in.quad_uv) * 1000.0);
    uint2 so_add_5 = so_to_uint_2 / uint2(7u, 7u) + so_to_uint_2 % uint2(3u, 3u) + (so_to_uint_2 >> 1u);
    uint2 so_add_3 = so_add_5 + (so_to_uint_2 << (mask & 31u)) + max(so_to_uint_2, uint2(mask, mask));
    int so_add_6 = so_sub_0 / 7 + (so_sub_0 - 5 * (so_sub_0 / 5));
    int so_sub_7 = so_add_6 + (so_sub_1 - count * (so_sub_1 / count)) - (so_sub_0 << 2);
    int so_add_8 = so_sub_7 + (so_sub_1 >> 1) + (so_sub_0 & so_sub_1) + (so_sub_0 | 3);
    int so_add_4 = so_add_8 + (so_sub_0 ^ so_sub_1) + ~so_sub_0;
    int3 so_clamp_9 = clamp(int3(so_sub_0, so_sub_1, count), (int3)(-2), (int3)5);
    float so_add_10 = ((float)so_add_4) * 0.001 + ((float)((bool)so_add_4));
    int3 so_min_11 = min(int3(so_sub_0, so_sub_1, count), int3(3, 3, 3));
    int3 so_add_12 = abs(int3(so_sub_0, so_sub_1, count)) + so_min_11 + so_clamp_9;
    float3 so_mul_13 = ((float3)(so_add_12 + sign(int3(so_sub_0, so_sub_1, count)))) * 0.01;
    so_out.color = float4(so_mul_13 + ((float)(so_add_3.x + so_add_3.y)) * 0.001, so_add_10);
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// ps_main: approximately 58 instruction slots used (0 texture, 58 arithmetic), 14 temporaries
