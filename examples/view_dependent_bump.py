"""View dependent bump mapping, from the note in shared/seed/.

Normal mapping misses that a rough surface such as sand shadows itself: looking toward a low sun
it should look dark, looking away bright. The note perturbs the normal-map normal toward the
light when the viewer looks away from it and away from the light when the viewer looks toward
it, the more the flatter the view:

    SCALE     = 1 - |dot(view, flat_normal)|        (optionally 0 inside a threshold angle)
    LIGHTPROJ = light - flat_normal * dot(flat_normal, light)
    PERTURB   = SCALE * LIGHTPROJ * dot(view, light)

then adds PERTURB to the normal from the map and renormalizes.
"""
import math

from dsl import Effect, abs_, cos, cross, dot, mat3, mat4, max_, named, normalize, saturate, texture, vec2, vec3, vec4


def vertex(v, scene):
    position = v.attribute("position", vec3)
    normal = v.attribute("normal", vec3)
    tangent = v.attribute("tangent", vec4)  # w: handedness of the bitangent
    uv = v.attribute("uv", vec2)
    model = v.uniform("model", mat4)
    normal_matrix = v.uniform("normal_matrix", mat3)
    view_proj = v.uniform("view_proj", mat4)
    eye_pos = v.uniform("eye_pos", vec3)
    light_pos = v.uniform("light_pos", vec4)  # w = 0: a direction, w = 1: a point

    world = named("world", model * vec4(position, 1.0))
    v.position(view_proj * world)
    v.out("uv", uv)

    to_eye = named("to_eye", eye_pos - world.xyz)
    to_light = named("to_light", light_pos.xyz if scene.light == "directional" else light_pos.xyz - world.xyz)
    n = named("normal_ws", normalize(normal_matrix * normal))
    t = named("tangent_ws", normalize((model * vec4(tangent.xyz, 0.0)).xyz))
    b = named("bitangent_ws", cross(n, t) * tangent.w)
    # into tangent space: rows of the TBN basis; left unnormalized so interpolation stays right
    v.out("view_ts", vec3(dot(t, to_eye), dot(b, to_eye), dot(n, to_eye)))
    v.out("light_ts", vec3(dot(t, to_light), dot(b, to_light), dot(n, to_light)))


def fragment(f, scene):
    uv = f.varying("uv", vec2)
    view = named("view", normalize(f.varying("view_ts", vec3)))  # fragment -> eye
    light = named("light", normalize(f.varying("light_ts", vec3)))  # fragment -> light
    flat_normal = vec3(0.0, 0.0, 1.0)  # tangent space: the surface's own normal is +Z

    n = named("n", texture(f.texture("normal_map"), uv).xyz * 2.0 - 1.0)

    # the note's SCALE; a threshold angle leaves views within it unperturbed
    threshold = f.uniform("threshold_deg", float) * (math.pi / 180.0)
    view_dot_normal = dot(view, flat_normal)
    facing = view_dot_normal if scene.front_facing_only else abs_(view_dot_normal)
    scale = named("scale", saturate(1.0 - facing / cos(threshold)))
    light_proj = named("light_proj", light - flat_normal * dot(flat_normal, light))
    perturb = named("perturb", f.uniform("strength", float) * scale * light_proj * dot(view, light))

    perturbed_normal = named("perturbed_normal", normalize(n + perturb))
    albedo = named("albedo", texture(f.texture("albedo_map"), uv))
    diffuse = named("diffuse", max_(dot(perturbed_normal, light), 0.0))
    lit = albedo.rgb * (f.uniform("ambient", vec3) + f.uniform("light_color", vec3) * diffuse)
    f.out("color", vec4(lit, albedo.a))


effect = Effect("view_dependent_bump", vertex, fragment, doc=__doc__)
