!!ARBfp1.0
# arb_branch, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
PARAM k = program.local[0];    # k so_pre0 unused unused
PARAM so_const[1] = { {1.0, 0.5, 0.0, 0.0} };
TEMP R0;
SUB R0.w, uv.y, uv.x;
MUL R0.z, uv.x, k.x;
SUB R0.y, uv.y, k.x;
CMP result.color.x, R0.w, R0.z, R0.y;
ADD R0.z, uv.y, so_const[0].x;
MUL R0.y, uv.x, uv.y;
CMP result.color.y, R0.w, R0.z, R0.y;
SUB R0.w, uv.x, so_const[0].y;
CMP result.color.z, R0.w, k.x, k.y;
MOV result.color.w, so_const[0].x;
END
# 10 instructions, 1 R-regs (10 ALU, 0 TEX, 0 texture indirections)
