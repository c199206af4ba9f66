// builtins, scene no_preshade: HLSL, Shader Model 5 style, written by shadeonce
// Matrices are column_major: uploaded column by column, mul(M, v) is the effect's M * v.

cbuffer so_VertexUniforms : register(b0)
{
    column_major float4x4 clip_from_quad : packoffset(c0);
};

cbuffer so_FragmentUniforms : register(b1)
{
    float period : packoffset(c0.x);
    float3 spread : packoffset(c1.x);
    column_major float4x4 frame : packoffset(c2);
    column_major float4x4 tilt : packoffset(c6);
};

struct so_VertexInput
{
    float2 corner : TEXCOORD0;
};

struct so_Varyings
{
    float4 so_position : SV_Position;
    float3 wave : TEXCOORD0;
    float4 shear : TEXCOORD1;
};

struct so_FragmentOutput
{
    float4 color : SV_Target0;
};

so_Varyings vs_main(so_VertexInput so_in)
{
    so_Varyings so_out;
    so_out.so_position = mul(clip_from_quad, float4(so_in.corner, float2(0.0, 1.0)));
    so_out.wave = float3(so_in.corner * 0.5, 0.25);
    so_out.shear = float4(so_in.corner * 0.125, float2(0.0625, -0.125));
    return so_out;
}

so_FragmentOutput ps_main(so_Varyings so_in)
{
    so_FragmentOutput so_out;
    float3 so_mul_0 = spread * so_in.wave;
    float3 so_mul_1 = so_mul_0 * 5.0;
    float so_neg_2 = -period;
    float4x4 so_columns_3 = transpose(float4x4(float4(1.0, so_in.shear.x, 0.0, so_in.shear.y), float4(so_in.shear.z, 1.0, so_in.shear.w, 0.0), float4(0.0, so_in.shear.y, 1.0, so_in.shear.x), float4(so_in.shear.w, 0.0, so_in.shear.z, 1.0)));
    float4x4 so_matmul_4 = mul(so_columns_3, frame);
    float4 so_column_5 = transpose(so_matmul_4)[1];
    float4 so_column_6 = transpose(so_matmul_4)[2];
    float4 so_column_7 = transpose(so_matmul_4)[3];
    float3 so_sub_8 = so_column_6.xyz * so_column_7.w - so_column_7.xyz * so_column_6.w;
    float4 so_column_9 = transpose(so_matmul_4)[0];
    float3 so_cross_10 = cross(so_column_9.xyz, so_column_5.xyz);
    float3 so_cross_11 = cross(so_column_6.xyz, so_column_7.xyz);
    float3 so_sub_12 = so_column_9.xyz * so_column_5.w - so_column_5.xyz * so_column_9.w;
    float so_div_13 = 1.0 / (dot(so_cross_10, so_sub_8) + dot(so_cross_11, so_sub_12));
    float3 so_mul_14 = so_sub_8 * so_div_13;
    float3 so_mul_15 = so_cross_11 * so_div_13;
    float3 so_mul_16 = so_sub_12 * so_div_13;
    float3 so_mul_17 = so_cross_10 * so_div_13;
    float3 so_cross_18 = cross(float3(1.0, so_in.shear.xy), float3(so_in.shear.z, float2(1.0, 0.0)));
    float so_div_19 = 1.0 / dot(so_cross_18, float3(so_in.shear.w, float2(0.0, 1.0)));
    so_out.color = float4(exp(so_in.wave) + log(so_in.wave * so_in.wave + 0.5) + tan(so_in.wave * 1.2) * 0.25 + (so_mul_1 - period * floor(so_mul_1 / period) + (spread - so_neg_2 * floor(spread / so_neg_2)) * 0.125) * 0.5 + mad(so_in.wave, spread, float3(0.5, -0.25, 1.0)) * 0.125 + (trunc(so_mul_0) + round(spread * 1.3) - ceil(so_mul_0 * 0.7)) * 0.0625 + (mul(float4x4(float4(cross(so_column_5.xyz, so_mul_14) + so_mul_15 * so_column_5.w, -dot(so_column_5.xyz, so_mul_15)), float4(cross(so_mul_14, so_column_9.xyz) - so_mul_15 * so_column_9.w, dot(so_column_9.xyz, so_mul_15)), float4(cross(so_column_7.xyz, so_mul_16) + so_mul_17 * so_column_7.w, -dot(so_column_7.xyz, so_mul_17)), float4(cross(so_mul_16, so_column_6.xyz) - so_mul_17 * so_column_6.w, dot(so_column_6.xyz, so_mul_17))), float4(so_in.wave, 1.0)).xyz * 0.25 + (mul((float3x3)tilt, so_in.wave) + mul(transpose((float3x3)frame), so_in.wave)) * 0.125 + (mul(float3x3(cross(float3(so_in.shear.z, float2(1.0, 0.0)), float3(so_in.shear.w, float2(0.0, 1.0))) * so_div_19, cross(float3(so_in.shear.w, float2(0.0, 1.0)), float3(1.0, so_in.shear.xy)) * so_div_19, so_cross_18 * so_div_19), so_in.wave) * determinant(transpose(float3x3(float3(1.0, so_in.shear.xy), float3(so_in.shear.z, float2(1.0, 0.0)), float3(so_in.shear.w, float2(0.0, 1.0))))) + determinant(so_columns_3) * 0.5) + (mul(transpose(float3x3(so_in.wave * 0.5, so_in.wave * 1.0, so_in.wave * (-1.0))), so_in.wave) + mul(transpose(float4x4(so_in.shear * float4(so_in.wave, 1.0).x, so_in.shear * float4(so_in.wave, 1.0).y, so_in.shear * float4(so_in.wave, 1.0).z, so_in.shear * float4(so_in.wave, 1.0).w)), so_in.shear).xyz) + mul(mul(frame, tilt), float4(so_in.wave, 1.0)).xyz * 0.125) + (asin(so_in.wave * 0.9) + acos(so_in.wave.zxy * 0.8) * 0.5 + atan(so_in.wave * 3.0) + atan2(so_in.wave.yzx, so_in.wave + 1.5)) * 0.25, dot(so_in.wave, so_in.wave));
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 137 instruction slots used (0 texture, 137 arithmetic), 20 temporaries
