!!ARBfp1.0
# arb_integer, scene default: fragment stage, written by shadeonce
OPTION ARB_draw_buffers;
ATTRIB uv = fragment.texcoord[0];
PARAM b = program.local[0];    # b unused unused unused
PARAM so_const[1] = { {0.0, 10.0, 1.0, 0.0} };
TEMP R0, R1, R2;
SUB R0.xy, b.x, so_const[0].x;
ABS R0.xy, R0.xyyy;
MUL R0.zw, uv.xxxy, so_const[0].y;
ABS R1.xy, R0.zwww;
FLR R1.xy, R1.xyyy;
CMP R0.zw, R0.zzzw, -R1.xxxy, R1.xxxy;
MUL R1.xy, R0.zwww, b.x;
ABS R1.zw, R0.zzzw;
ABS R2.w, b.x;
RCP R2.z, R2.w;
MUL R2.xy, R1.zwww, R2.z;
FLR R2.xy, R2.xyyy;
MAD R1.zw, -R2.xxxy, R2.w, R1.zzzw;
SUB R2.zw, R1.zzzw, R2.w;
CMP R2.zw, R2.zzzw, so_const[0].x, so_const[0].z;
ADD R2.xy, R2.xyyy, R2.zwww;
CMP R1.zw, R1.zzzw, so_const[0].z, so_const[0].x;
SUB R2.xy, R2.xyyy, R1.zwww;
CMP R1.xy, R1.xyyy, -R2.xyyy, R2.xyyy;
CMP result.color[0].xy, -R0.xyyy, R1.xyyy, so_const[0].x;
MAD R1.xy, -b.x, R1.xyyy, R0.zwww;
CMP result.color[0].zw, -R0.xxxy, R1.xxxy, so_const[0].x;
SUB R0.y, R0.z, R0.w;
SUB R0.x, R0.z, b.x;
MUL R1.w, R0.w, b.x;
CMP result.color[1].x, R0.y, R0.x, R1.w;
ADD result.color[1].y, R0.z, R0.w;
MOV result.color[1].zw, so_const[0].xxxz;
END
# 28 instructions, 3 R-regs (28 ALU, 0 TEX, 0 texture indirections)
