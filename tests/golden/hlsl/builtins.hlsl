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
    float4 so_construct_20 = float4(1.0, so_in.shear.x, 0.0, so_in.shear.y);
    float4 so_construct_21 = float4(so_in.shear.z, 1.0, so_in.shear.w, 0.0);
    float4 so_construct_22 = float4(0.0, so_in.shear.y, 1.0, so_in.shear.x);
    float4 so_construct_23 = float4(so_in.shear.w, 0.0, so_in.shear.z, 1.0);
    float4x4 so_columns_3 = transpose(float4x4(so_construct_20, so_construct_21, so_construct_22, so_construct_23));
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
    float3 so_add_24 = exp(so_in.wave) + log(so_in.wave * so_in.wave + 0.5) + tan(so_in.wave * 1.2) * 0.25;
    float3 so_add_25 = asin(so_in.wave * 0.9) + acos(so_in.wave.zxy * 0.8) * 0.5 + atan(so_in.wave * 3.0);
    float3 so_add_26 = mul((float3x3)tilt, so_in.wave) + mul(transpose((float3x3)frame), so_in.wave);
    float3x3 so_columns_27 = transpose(float3x3(so_in.wave * 0.5, so_in.wave * 1.0, so_in.wave * (-1.0)));
    float3 so_cross_28 = cross(float3(so_in.shear.w, float2(0.0, 1.0)), float3(1.0, so_in.shear.xy));
    float3 so_mul_29 = (trunc(so_mul_0) + round(spread * 1.3) - ceil(so_mul_0 * 0.7)) * 0.0625;
    float3 so_add_30 = cross(so_column_5.xyz, so_mul_14) + so_mul_15 * so_column_5.w;
    float3 so_sub_31 = cross(so_mul_14, so_column_9.xyz) - so_mul_15 * so_column_9.w;
    float3 so_add_32 = cross(so_column_7.xyz, so_mul_16) + so_mul_17 * so_column_7.w;
    float3 so_sub_33 = cross(so_mul_16, so_column_6.xyz) - so_mul_17 * so_column_6.w;
    float3 so_mul_34 = (so_add_25 + atan2(so_in.wave.yzx, so_in.wave + 1.5)) * 0.25;
    float3 so_mul_35 = mul(mul(frame, tilt), float4(so_in.wave, 1.0)).xyz * 0.125;
    float3 so_mul_36 = mad(so_in.wave, spread, float3(0.5, -0.25, 1.0)) * 0.125;
    float3 so_mul_37 = (spread - so_neg_2 * floor(spread / so_neg_2)) * 0.125;
    float3 so_add_38 = so_add_24 + (so_mul_1 - period * floor(so_mul_1 / period) + so_mul_37) * 0.5;
    float4 so_mul_39 = so_in.shear * float4(so_in.wave, 1.0).x;
    float4 so_mul_40 = so_in.shear * float4(so_in.wave, 1.0).y;
    float4 so_mul_41 = so_in.shear * float4(so_in.wave, 1.0).z;
    float4 so_mul_42 = so_in.shear * float4(so_in.wave, 1.0).w;
    float4 so_matmul_43 = mul(transpose(float4x4(so_mul_39, so_mul_40, so_mul_41, so_mul_42)), so_in.shear);
    float3 so_add_44 = mul(so_columns_27, so_in.wave) + so_matmul_43.xyz;
    float3 so_add_45 = so_add_38 + so_mul_36 + so_mul_29;
    float so_neg_46 = -dot(so_column_5.xyz, so_mul_15);
    float so_neg_47 = -dot(so_column_7.xyz, so_mul_17);
    float so_mul_48 = determinant(so_columns_3) * 0.5;
    float so_dot_49 = dot(so_column_9.xyz, so_mul_15);
    float so_dot_50 = dot(so_column_6.xyz, so_mul_17);
    float so_dot_51 = dot(so_in.wave, so_in.wave);
    float3 so_mul_52 = so_cross_28 * so_div_19;
    float3 so_mul_53 = so_cross_18 * so_div_19;
    float3 so_mul_54 = so_add_26 * 0.125;
    float3 so_construct_55 = float3(so_in.shear.z, float2(1.0, 0.0));
    float3 so_mul_56 = cross(so_construct_55, float3(so_in.shear.w, float2(0.0, 1.0))) * so_div_19;
    float3 so_matmul_57 = mul(float3x3(so_mul_56, so_mul_52, so_mul_53), so_in.wave);
    float3 so_construct_58 = float3(so_in.shear.w, float2(0.0, 1.0));
    float3x3 so_columns_59 = transpose(float3x3(float3(1.0, so_in.shear.xy), so_construct_55, so_construct_58));
    float3 so_add_60 = so_matmul_57 * determinant(so_columns_59) + so_mul_48;
    float4 so_construct_61 = float4(so_add_30, so_neg_46);
    float4 so_construct_62 = float4(so_sub_31, so_dot_49);
    float4 so_construct_63 = float4(so_add_32, so_neg_47);
    float4 so_construct_64 = float4(so_sub_33, so_dot_50);
    float4x4 so_rows_65 = float4x4(so_construct_61, so_construct_62, so_construct_63, so_construct_64);
    float3 so_add_66 = mul(so_rows_65, float4(so_in.wave, 1.0)).xyz * 0.25 + so_mul_54 + so_add_60;
    so_out.color = float4(so_add_45 + (so_add_66 + so_add_44 + so_mul_35) + so_mul_34, so_dot_51);
    return so_out;
}

// vs_main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
// ps_main: approximately 137 instruction slots used (0 texture, 137 arithmetic), 67 temporaries
