!!ARBfp1.0
# arb_kinds, scene default: fragment stage, written by shadeonce
OPTION ARB_fragment_program_shadow;
ATTRIB coord = fragment.texcoord[0];
PARAM so_const[1] = { {2.0, -1.0, 0.0, 0.0} };
TEMP R0, R1, R2, R3;
TEX R0, coord.xyyy, texture[0], 2D;
TEX R1, coord.xyzz, texture[2], 3D;
TEX R2.x, coord.xyzz, texture[3], SHADOW2D;
MAD R2.yzw, coord.xxyz, so_const[0].x, so_const[0].y;
TEX R3, R2.yzww, texture[1], CUBE;
ADD R0, R0, R3;
ADD R0, R0, R1;
MUL result.color, R0, R2.x;
END
# 8 instructions, 4 R-regs (4 ALU, 4 TEX, 2 texture indirections)
