!!ARBfp1.0
# arb_nested, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
PARAM so_const[1] = { {0.5, 0.0, 1.0, 0.25} };
TEMP R0, R1, R2;
SUB R0.xy, uv.xyyy, so_const[0].x;
MOV R0.z, so_const[0].y;
MOV R0.w, so_const[0].y;
DP3 R0.w, R0.xyzz, R0.xyww;
ADD R0.w, R0.w, so_const[0].z;
RCP R0.w, R0.w;
SUB R0.z, so_const[0].x, R0.w;
SUB R0.xy, uv.xyyy, so_const[0].w;
MOV R1.xy, R0.xyyy;
MOV R1.z, so_const[0].y;
MOV R2.xy, R0.xyyy;
MOV R2.z, so_const[0].y;
DP3 R1.w, R1.xyzz, R2.xyzz;
ADD R1.w, R1.w, so_const[0].z;
RCP R1.w, R1.w;
SUB R0.y, so_const[0].x, R1.w;
SUB R1.xy, uv.xyyy, so_const[0].y;
MOV R1.z, so_const[0].y;
MOV R2.xy, R1.xyyy;
MOV R2.z, so_const[0].y;
DP3 R1.z, R1.xyzz, R2.xyzz;
ADD R1.z, R1.z, so_const[0].z;
RCP R1.z, R1.z;
SUB R0.x, so_const[0].x, R1.z;
ADD R1.z, so_const[0].y, R1.z;
CMP R1.z, R0.x, R1.z, so_const[0].y;
ADD R1.w, R1.z, R1.w;
MUL R1.z, R1.z, so_const[0].x;
CMP R1.w, R0.y, R1.w, R1.z;
ADD R0.w, R1.w, R0.w;
MUL R1.w, R1.w, so_const[0].x;
CMP result.color.x, R0.z, R0.w, R1.w;
CMP R0.w, R0.x, so_const[0].z, so_const[0].y;
ADD R0.x, R0.w, so_const[0].z;
CMP R0.w, R0.y, R0.x, R0.w;
ADD R0.y, R0.w, so_const[0].z;
CMP result.color.y, R0.z, R0.y, R0.w;
MOV result.color.zw, so_const[0].yyyz;
END
# 38 instructions, 3 R-regs (38 ALU, 0 TEX, 0 texture indirections)
