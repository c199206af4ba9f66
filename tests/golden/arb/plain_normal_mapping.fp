!!ARBfp1.0
# plain_normal_mapping, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
ATTRIB light_ts = fragment.texcoord[1];
PARAM light_color = program.local[0];    # light_color.x light_color.y light_color.z 0.0
PARAM ambient = program.local[1];    # ambient.x ambient.y ambient.z 1.0
PARAM so_const[1] = { {2.0, -1.0, 1.1754943508222875e-38, 0.0} };
TEMP R0, R1, R2;
TEX R0, uv.xyyy, texture[1], 2D;
TEX R1.xyz, uv.xyyy, texture[0], 2D;
MAD R1.xyz, R1.xyzz, so_const[0].x, so_const[0].y;
DP3 R2.w, R1.xyzz, R1.xyzz;
DP3 R2.z, light_ts.xyzz, light_ts.xyzz;
MAX R2.zw, R2.zzzw, so_const[0].z;
RSQ R2.z, R2.z;
MUL R2.xyz, light_ts.xyzz, R2.z;
DP3 R1.w, R1.xyzz, R2.xyzz;
RSQ R2.w, R2.w;
MUL_SAT R1.w, R1.w, R2.w;
MAD R1, light_color, R1.w, ambient;
MUL result.color, R0, R1;
END
# 13 instructions, 3 R-regs (11 ALU, 2 TEX, 1 texture indirection)
