!!ARBfp1.0
# toon_rim, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
ATTRIB view_ts = fragment.texcoord[1];
PARAM cut = program.local[0];    # cut rim_start unused unused
PARAM rim_color = program.local[1];    # rim_color.x rim_color.y rim_color.z unused
PARAM so_const[2] = { {1.0, 0.5, 1.1754943508222875e-38, 2.0}, {3.0, 0.0, 0.0, 0.0} };
TEMP R0, R1;
TEX R0, uv.xyyy, texture[0], 2D;
SUB R1.w, cut.x, R0.y;
CMP R1.w, R1.w, so_const[0].x, so_const[0].y;
MUL R0.xyz, R0.xyzz, R1.w;
DP3 R1.w, view_ts.xyzz, view_ts.xyzz;
MAX R1.w, R1.w, so_const[0].z;
RSQ R1.w, R1.w;
MUL R1.w, view_ts.z, R1.w;
ABS R1.w, R1.w;
SUB R1.w, so_const[0].x, R1.w;
SUB R1.w, R1.w, cut.y;
SUB R1.z, so_const[0].x, cut.y;
RCP R1.z, R1.z;
MUL_SAT R1.w, R1.w, R1.z;
MUL R1.z, R1.w, R1.w;
MAD R1.w, -R1.w, so_const[0].w, so_const[1].x;
MUL R1.w, R1.z, R1.w;
LRP result.color.xyz, R1.w, rim_color.xyzz, R0.xyzz;
MOV result.color.w, R0.w;
END
# 19 instructions, 2 R-regs (18 ALU, 1 TEX, 1 texture indirection)
