!!ARBfp1.0
# builtins_arb, scene default: fragment stage, written by shadeonce
ATTRIB wave = fragment.texcoord[0];
PARAM spread = program.local[0];    # spread.x spread.y spread.z unused
PARAM so_pre1 = program.local[1];    # so_pre1.x so_pre1.y so_pre1.z unused
PARAM period = program.local[2];    # period unused unused unused
PARAM so_pre0 = program.local[3];    # so_pre0.x so_pre0.y so_pre0.z unused
PARAM so_const[3] = { {0.7, 0.5, -0.25, 1.0}, {5.0, 1.2, 1.4426950408889634, 0.6931471805599453}, {0.25, 0.125, 0.0625, 0.0} };
TEMP R0, R1, R2, R3, R4, R5, R6;
MUL R0.xyz, spread.xyzz, wave.xyzz;
FLR R1.xyz, -R0.xyzz;
FLR R2.xyz, R0.xyzz;
CMP R1.xyz, R0.xyzz, -R1.xyzz, R2.xyzz;
ADD R1.xyz, R1.xyzz, so_pre1.xyzz;
MUL R2.xyz, R0.xyzz, so_const[0].x;
FLR R2.xyz, -R2.xyzz;
SUB R1.xyz, R1.xyzz, -R2.xyzz;
MAD R2.xyz, wave.xyzz, spread.xyzz, so_const[0].yzww;
MUL R0.xyz, R0.xyzz, so_const[1].x;
RCP R0.w, period.x;
MUL R3.xyz, R0.xyzz, R0.w;
FLR R3.xyz, R3.xyzz;
MAD R3.xyz, -period.x, R3.xyzz, R0.xyzz;
ADD R3.xyz, R3.xyzz, so_pre0.xyzz;
MUL R0.xyz, wave.xyzz, so_const[1].y;
SIN R4.w, R0.x;
SIN R4.z, R0.y;
SIN R4.y, R0.z;
COS R0.w, R0.x;
COS R0.y, R0.y;
COS R0.z, R0.z;
RCP R5.w, R0.w;
RCP R5.z, R0.y;
RCP R5.y, R0.z;
MUL R4.yzw, R4.yyzw, R5.yyzw;
MAD R0.xyz, wave.xyzz, wave.xyzz, so_const[0].y;
LG2 R5.w, R0.x;
LG2 R5.z, R0.y;
LG2 R5.y, R0.z;
MUL R0.xyz, wave.xyzz, so_const[1].z;
EX2 R6.w, R0.x;
EX2 R6.z, R0.y;
EX2 R6.y, R0.z;
MAD R5.yzw, R5.yyzw, so_const[1].w, R6.yyzw;
MAD R4.yzw, R4.yyzw, so_const[2].x, R5.yyzw;
MAD R3.xyz, R3.xyzz, so_const[0].y, R4.wzyy;
MAD R2.xyz, R2.xyzz, so_const[2].y, R3.xyzz;
MAD result.color.xyz, R1.xyzz, so_const[2].z, R2.xyzz;
DP3 result.color.w, wave.xyzz, wave.xyzz;
END
# 40 instructions, 7 R-regs (40 ALU, 0 TEX, 0 texture indirections)
