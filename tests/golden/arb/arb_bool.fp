!!ARBfp1.0
# arb_bool, scene default: fragment stage, written by shadeonce
OPTION ARB_draw_buffers;
ATTRIB uv = fragment.texcoord[0];
PARAM flag = program.local[0];    # flag unused unused unused
PARAM so_const[1] = { {0.0, 1.0, 0.5, 0.25} };
TEMP R0;
SUB R0.w, so_const[0].x, uv.x;
CMP R0.w, R0.w, so_const[0].y, so_const[0].x;
SUB R0.z, uv.x, so_const[0].y;
CMP R0.z, R0.z, so_const[0].y, so_const[0].x;
MUL R0.w, R0.w, R0.z;
SUB R0.z, so_const[0].y, R0.w;
SUB R0.y, so_const[0].z, uv.y;
CMP R0.y, R0.y, so_const[0].y, so_const[0].x;
MAX R0.z, R0.z, R0.y;
SUB R0.y, R0.z, flag.x;
ABS R0.y, R0.y;
SUB R0.y, so_const[0].x, R0.y;
CMP result.color[0].y, R0.y, so_const[0].y, so_const[0].x;
MAD R0.y, -R0.z, flag.x, so_const[0].x;
CMP result.color[0].z, R0.y, so_const[0].y, so_const[0].w;
SUB result.color[0].w, so_const[0].y, R0.z;
SGE result.color[1].x, uv.y, so_const[0].w;
SGE result.color[1].y, uv.y, uv.x;
MOV result.color[0].x, R0.w;
MOV result.color[1].zw, so_const[0].xxxy;
END
# 20 instructions, 1 R-regs (20 ALU, 0 TEX, 0 texture indirections)
