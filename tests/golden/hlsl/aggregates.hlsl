// aggregates, scene default: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

struct Light
{
    float3 position;
    float3 color;
    bool on;
};

struct Falloff
{
    float weights[3];
    int steps;
};


cbuffer so_FragmentUniforms : register(b1)
{
    Light lights[4] : packoffset(c0);
    float gains[4] : packoffset(c8);
    bool masks[3] : packoffset(c12);
    float2 offsets[2] : packoffset(c15);
    Falloff falloff : packoffset(c17);
    Light key : packoffset(c21);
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
    int so_sub_0 = ((int)(so_in.quad_uv.x * 6.0)) - 1;
    int so_clamp_1 = clamp(so_sub_0, 0, 3);
    Light so_index_2 = lights[so_clamp_1];
    float3 so_select_7 = (bool3)so_index_2.on ? so_index_2.color : float3(0.0, 0.0, 0.0);
    float3 so_add_3 = so_select_7 + so_index_2.position * gains[clamp(so_sub_0 + 1, 0, 3)] + key.color;
    int so_clamp_4 = clamp(so_sub_0, 0, 2);
    float so_make_array_5[4] = { so_in.quad_uv.x, so_in.quad_uv.y, 0.5, 0.25 };
    float so_set_index_6[4] = so_make_array_5;
    so_set_index_6[so_clamp_1] = 2.0;
    float so_add_8 = falloff.weights[so_clamp_4] + ((float)falloff.steps);
    float so_select_9 = masks[so_clamp_4] ? so_set_index_6[clamp(so_sub_0 + 2, 0, 3)] : so_add_8;
    float so_add_10 = so_select_9 + offsets[clamp(so_sub_0, 0, 1)].y + so_set_index_6[so_clamp_1];
    so_out.color = float4(so_add_3.xy * so_in.quad_uv, so_add_3.z, so_add_10);
    return so_out;
}

// vs_main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
// ps_main: approximately 35 instruction slots used (0 texture, 35 arithmetic), 11 temporaries
