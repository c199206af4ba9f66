"""Skeletal animation: a port of LearnOpenGL's skinning vertex shader
(src/8.guest/2020/skeletal_animation/anim_model.vs), with a simple lit fragment stage.

Each vertex names up to four bones (boneIds) with weights; the skinned position is the weighted
sum of the bones' final matrices applied to it. The original's loop rules are kept: an id of -1
is an unused slot and is skipped; an id at or past MAX_BONES means the vertex is not skinned: it
takes its own position, and the loop stops. The interface is the original's: attributes pos,
norm, tex, boneIds (ivec4), weights; uniforms projection, view, model and the array
finalBonesMatrices[100]; the varying TexCoords. (The original also declares tangent and
bitangent, which it never reads: they are left out.)

The fragment stage is not the original's (which only samples a texture): it lights the texture
texture_diffuse1 with one directional light `lightDir`, so the vertex stage also writes the
skinned normal `Normal` (the original computes each bone's mat3 * norm and drops it).
"""
from dsl import (Effect, array, cond, dot, fori_loop, int_, ivec4, mat3, mat4, max_, normalize, texture, vec2,
                 vec3, vec4)

MAX_BONES = 100
MAX_BONE_INFLUENCE = 4


def vertex(v, scene):
    pos = v.attribute("pos", vec3, kind="position")
    norm = v.attribute("norm", vec3, kind="unit")
    tex = v.attribute("tex", vec2, kind="texcoord")
    bone_ids = v.attribute("boneIds", ivec4, range=(-1, MAX_BONES + 3))
    weights = v.attribute("weights", vec4, range=(0.0, 1.0))
    projection = v.uniform("projection", mat4, kind="invertible")
    view = v.uniform("view", mat4, kind="transform")
    model = v.uniform("model", mat4, kind="transform")
    bones = v.uniform("finalBonesMatrices", array(mat4, MAX_BONES), kind="transform")

    # the four slots as arrays, so that the loop counter can index them
    ids = array(int_, MAX_BONE_INFLUENCE)(bone_ids.x, bone_ids.y, bone_ids.z, bone_ids.w)
    shares = array(float, MAX_BONE_INFLUENCE)(weights.x, weights.y, weights.z, weights.w)
    position = vec4(pos, 1.0)

    def influence(i, total_position, total_normal, stopped):
        bone = ids[i]

        def unskinned():  # an id past the bones: the vertex as it is, and stop
            return position, norm, True

        def add_bone():
            matrix = bones[bone]
            return (total_position + matrix * position * shares[i],
                    # mat3(matrix) * norm, written as a direction (w = 0) times the bone: ARB's relative
                    # addressing multiplies by the uniform's rows, not by a 3x3 taken out of it
                    total_normal + (matrix * vec4(norm, 0.0)).xyz * shares[i], False)

        def used_slot():
            return cond(bone >= MAX_BONES, unskinned, add_bone)

        def skipped():  # the -1 slot (continue), or any slot after the loop stopped (break)
            return total_position, total_normal, stopped

        return cond(stopped | (bone == -1), skipped, used_slot)

    total_position, total_normal, _ = fori_loop(0, MAX_BONE_INFLUENCE, influence,
                                                (vec4(0.0), vec3(0.0), False))
    view_model = view * model
    v.position(projection * view_model * total_position)
    v.out("TexCoords", tex)
    v.out("Normal", mat3(model) * total_normal)


def fragment(f, scene):
    tex_coords = f.varying("TexCoords", vec2, kind="texcoord")
    normal = normalize(f.varying("Normal", vec3, kind="direction"))
    light_dir = f.uniform("lightDir", vec3, kind="unit")  # toward the light
    albedo = texture(f.texture("texture_diffuse1"), tex_coords)
    lambert = max_(dot(normal, light_dir), 0.0)
    f.out("FragColor", vec4(albedo.rgb * (0.2 + 0.8 * lambert), albedo.a))


effect = Effect("skinning", vertex, fragment, doc=__doc__)
