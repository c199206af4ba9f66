!!ARBfp1.0
# arb_discard, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
PARAM so_const[2] = { {0.2, 1.0, 0.0, 1.5}, {0.5, 1.0, 0.0, 0.0} };
TEMP R0;
SUB R0.w, uv.x, so_const[0].x;
CMP R0.w, R0.w, so_const[0].y, so_const[0].z;
SUB R0.z, so_const[0].w, uv.y;
CMP R0.z, R0.z, so_const[0].y, so_const[0].z;
MAX R0.w, R0.w, R0.z;
KIL -R0.w;
MOV result.color.xy, uv.xyyy;
MOV result.color.zw, so_const[1].xxxy;
END
# 8 instructions, 1 R-regs (7 ALU, 1 TEX, 0 texture indirections)
