#version 330 core
// Hand-written baseline of examples/skinning.py's vertex stage, for docs/ports.md: LearnOpenGL's
// skeletal animation shader (src/8.guest/2020/skeletal_animation/anim_model.vs) written again
// from its mathematics, as an engine programmer would: up to four bones, an id of -1 is an unused
// slot, an id past the bones leaves the vertex unskinned. Like the port it also skins the normal
// for the lit fragment stage, and leaves out the tangent and bitangent the original never reads.
// benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

layout(location = 0) in vec3 pos;
layout(location = 1) in vec3 norm;
layout(location = 2) in vec2 tex;
layout(location = 5) in ivec4 boneIds;
layout(location = 6) in vec4 weights;

uniform mat4 projection;
uniform mat4 view;
uniform mat4 model;

const int MAX_BONES = 100;
const int MAX_BONE_INFLUENCE = 4;
uniform mat4 finalBonesMatrices[MAX_BONES];

out vec2 TexCoords;
out vec3 Normal;

void main()
{
    vec4 position = vec4(pos, 1.0);
    vec4 totalPosition = vec4(0.0);
    vec3 totalNormal = vec3(0.0);
    for (int i = 0; i < MAX_BONE_INFLUENCE; ++i) {
        int bone = boneIds[i];
        if (bone == -1)
            continue;
        if (bone >= MAX_BONES) {
            totalPosition = position;
            totalNormal = norm;
            break;
        }
        mat4 boneMatrix = finalBonesMatrices[bone];
        totalPosition += boneMatrix * position * weights[i];
        totalNormal += mat3(boneMatrix) * norm * weights[i];
    }

    mat4 viewModel = view * model;
    gl_Position = projection * viewModel * totalPosition;
    TexCoords = tex;
    Normal = mat3(model) * totalNormal;
}
