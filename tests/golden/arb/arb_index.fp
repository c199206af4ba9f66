!!ARBfp1.0
# arb_index, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
PARAM weights[4] = { program.local[0..3] };    # registers of weights
PARAM so_const[2] = { {4.0, 3.0, 2.0, 1.0}, {0.0, 9.0, 1.0, 0.0} };
TEMP R0, R1;
MUL R0.w, uv.x, so_const[0].x;
ABS R0.z, R0.w;
FLR R0.z, R0.z;
CMP R0.w, R0.w, -R0.z, R0.z;
SUB R0.z, R0.w, so_const[0].y;
SUB R0.y, R0.w, so_const[0].z;
SUB R0.w, R0.w, so_const[0].w;
CMP R0.x, R0.w, weights[0].x, weights[1].x;
CMP R0.x, R0.y, R0.x, weights[2].x;
CMP result.color.x, R0.z, R0.x, weights[3].x;
MUL R0.x, uv.y, so_const[0].y;
ABS R1.w, R0.x;
FLR R1.w, R1.w;
CMP R0.x, R0.x, -R1.w, R1.w;
SUB R1.w, so_const[1].x, R0.x;
MUL R1.z, so_const[1].x, uv.y;
CMP R1.w, R1.w, R1.z, so_const[1].y;
SUB R1.z, R0.x, so_const[0].w;
ABS R1.z, R1.z;
MUL R1.y, so_const[0].w, uv.y;
CMP R1.z, -R1.z, R1.y, so_const[1].y;
CMP R0.w, R0.w, R1.w, R1.z;
SUB R1.w, R0.x, so_const[0].z;
ABS R1.w, R1.w;
MUL R1.z, so_const[0].z, uv.y;
CMP R1.w, -R1.w, R1.z, so_const[1].y;
CMP R0.w, R0.y, R0.w, R1.w;
SUB R0.y, R0.x, so_const[0].y;
MUL R0.x, so_const[0].y, uv.y;
CMP R0.y, R0.y, R0.x, so_const[1].y;
CMP result.color.y, R0.z, R0.w, R0.y;
MOV result.color.zw, so_const[1].xxxz;
END
# 32 instructions, 2 R-regs (32 ALU, 0 TEX, 0 texture indirections)
