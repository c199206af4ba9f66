!!ARBfp1.0
# view_dependent_bump, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
ATTRIB view_ts = fragment.texcoord[1];
ATTRIB light_ts = fragment.texcoord[2];
PARAM strength = program.local[0];    # strength unused unused unused
PARAM light_color = program.local[1];    # light_color.x light_color.y light_color.z 0.0
PARAM ambient = program.local[2];    # ambient.x ambient.y ambient.z 1.0
PARAM so_const[1] = { {1.1754943508222875e-38, 2.0, -1.0, 0.0} };
TEMP R0, R1, R2;
TEX R0, uv.xyyy, texture[1], 2D;
TEX R1.xyz, uv.xyyy, texture[0], 2D;
DP3 R2.w, view_ts.xyzz, view_ts.xyzz;
DP3 R2.z, light_ts.xyzz, light_ts.xyzz;
MAX R2.zw, R2.zzzw, so_const[0].x;
RSQ R2.z, R2.z;
MUL R2.xyz, light_ts.xyzz, R2.z;
DP3 R1.w, view_ts.xyzz, R2.xyzz;
RSQ R2.w, R2.w;
MUL R1.w, R1.w, R2.w;
MUL R2.w, view_ts.z, R2.w;
ABS R2.w, R2.w;
MAD R2.w, -strength.x, R2.w, strength.x;
MUL R1.w, R1.w, R2.w;
MAD R1.xyz, R1.xyzz, so_const[0].y, so_const[0].z;
MAD R1.xy, R2.xyyy, R1.w, R1.xyyy;
DP3 R2.w, R1.xyzz, R2.xyzz;
DP3 R1.w, R1.xyzz, R1.xyzz;
MAX R1.w, R1.w, so_const[0].x;
RSQ R1.w, R1.w;
MUL_SAT R2.w, R2.w, R1.w;
MAD R2, light_color, R2.w, ambient;
MUL result.color, R0, R2;
END
# 23 instructions, 3 R-regs (21 ALU, 2 TEX, 1 texture indirection)
