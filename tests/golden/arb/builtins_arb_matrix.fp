!!ARBfp1.0
# builtins_arb_matrix, scene no_preshade: fragment stage, written by shadeonce
ATTRIB wave = fragment.texcoord[0];
ATTRIB shear = fragment.texcoord[1];
PARAM tilt[4] = { program.local[0..3] };    # rows of tilt
PARAM frame[4] = { program.local[4..7] };    # rows of frame
PARAM so_const[1] = { {0.5, 1.0, 0.0, 0.125} };
TEMP R0, R1, R2, R3, R4, R5;
DPH R0.w, wave.xyzz, tilt[0];
DPH R0.z, wave.xyzz, tilt[1];
DPH R0.y, wave.xyzz, tilt[2];
DPH R0.x, wave.xyzz, tilt[3];
DP4 R1.w, frame[0], R0.wzyx;
DP4 R1.z, frame[1], R0.wzyx;
DP4 R1.y, frame[2], R0.wzyx;
MUL R0.xyz, frame[0].xyzz, wave.x;
MAD R0.xyz, frame[1].xyzz, wave.y, R0.xyzz;
MAD R0.xyz, frame[2].xyzz, wave.z, R0.xyzz;
MAD R0.xyz, frame[3].xyzz, so_const[0].x, R0.xyzz;
ADD R1.yzw, R1.yyzw, R0.zzyx;
MUL R0.xyz, wave.xyzz, shear.z;
MUL R2.xyz, wave.xyzz, shear.x;
MUL R3.xyz, wave.xyzz, shear.y;
MUL R3.xyz, R3.xyzz, wave.y;
MAD R2.xyz, R2.xyzz, wave.x, R3.xyzz;
MAD R0.xyz, R0.xyzz, wave.z, R2.xyzz;
MOV R2.x, so_const[0].y;
MOV R2.yz, shear.xxyy;
MOV R3.x, shear.z;
MOV R3.yz, so_const[0].yyzz;
XPD R2.xyz, R2.xyzz, R3.xyzz;
MOV R3.x, shear.w;
MOV R3.yz, so_const[0].zzyy;
DP3 R3.w, R2.xyzz, R3.xyzz;
MOV R3.x, shear.z;
MOV R3.yz, so_const[0].yyzz;
MOV R4.x, shear.w;
MOV R4.yz, so_const[0].zzyy;
XPD R3.xyz, R3.xyzz, R4.xyzz;
RCP R0.w, R3.w;
MUL R3.xyz, R3.xyzz, R0.w;
DP3 R3.z, R3.xyzz, wave.xyzz;
MOV R4.x, shear.w;
MOV R4.yz, so_const[0].zzyy;
MOV R5.x, so_const[0].y;
MOV R5.yz, shear.xxyy;
XPD R4.xyz, R4.xyzz, R5.xyzz;
MUL R4.xyz, R4.xyzz, R0.w;
DP3 R3.y, R4.xyzz, wave.xyzz;
MUL R2.xyz, R2.xyzz, R0.w;
DP3 R3.x, R2.xyzz, wave.xyzz;
MAD R0.xyz, R0.xyzz, R3.w, R3.zyxx;
MAD result.color.xyz, R1.wzyy, so_const[0].w, R0.xyzz;
DP3 result.color.w, wave.xyzz, wave.xyzz;
END
# 46 instructions, 6 R-regs (46 ALU, 0 TEX, 0 texture indirections)
