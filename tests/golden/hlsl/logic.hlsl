// logic, scene default: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_FragmentUniforms : register(b1)
{
    bool enabled : packoffset(c0.x);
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
    int so_sub_0 = ((int)(so_in.quad_uv.x * 20.0)) - 10;
    int so_to_int_1 = (int)(so_in.quad_uv.y * 9.0);
    bool3 so_gt_5 = int3(so_sub_0, so_to_int_1, 2) > int3(0, 0, 0);
    bool3 so_and_2 = so_gt_5 && (int3(so_sub_0, so_to_int_1, 2) < int3(6, 6, 6));
    bool3 so_or_3 = so_and_2 || (!(int3(so_sub_0, so_to_int_1, 2) == int3(2, 2, 2)));
    bool so_or_4 = ((so_sub_0 < 3) && enabled) || ((!(so_sub_0 > 7)) != (so_sub_0 == 4));
    int3 so_select_6 = so_or_3 ? int3(so_sub_0, so_to_int_1, 2) : -int3(so_sub_0, so_to_int_1, 2);
    float3 so_add_7 = ((float3)so_select_6) * 0.1 + ((float3)((bool3)so_or_4 ? so_and_2 : so_or_3));
    so_out.color = float4(so_add_7, (so_or_4 ? 1.0 : 0.0) + ((float)(so_and_2 != so_or_3).x));
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// ps_main: approximately 29 instruction slots used (0 texture, 29 arithmetic), 8 temporaries
