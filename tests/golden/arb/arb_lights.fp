!!ARBfp1.0
# arb_lights, scene default: fragment stage, written by shadeonce
ATTRIB uv = fragment.texcoord[0];
PARAM lights[6] = { program.local[0..5] };    # registers of lights
PARAM so_const[1] = { {1.0, 0.0, 0.0, 0.0} };
TEMP R0, R1, R2;
SUB R0.xy, lights[4].xyyy, uv.xyyy;
MOV R0.z, lights[4].z;
MOV R0.w, lights[4].z;
DP3 R0.w, R0.xyzz, R0.xyww;
ADD R0.w, R0.w, so_const[0].x;
RCP R0.w, R0.w;
SUB R0.xy, lights[2].xyyy, uv.xyyy;
MOV R0.z, lights[2].z;
MOV R1.xy, R0.xyyy;
MOV R1.z, lights[2].z;
DP3 R0.z, R0.xyzz, R1.xyzz;
ADD R0.z, R0.z, so_const[0].x;
RCP R0.z, R0.z;
SUB R0.xy, lights[0].xyyy, uv.xyyy;
MOV R1.xy, R0.xyyy;
MOV R1.z, lights[0].z;
MOV R2.xy, R0.xyyy;
MOV R2.z, lights[0].z;
DP3 R1.w, R1.xyzz, R2.xyzz;
ADD R1.w, R1.w, so_const[0].x;
RCP R1.w, R1.w;
MAD R1.xyz, lights[1].xyzz, R1.w, so_const[0].y;
MAD R0.xyz, lights[3].xyzz, R0.z, R1.xyzz;
MAD result.color.xyz, lights[5].xyzz, R0.w, R0.xyzz;
MOV result.color.w, so_const[0].x;
END
# 25 instructions, 3 R-regs (25 ALU, 0 TEX, 0 texture indirections)
