"""View dependent bump mapping, from the note in shared/seed/.

Normal mapping misses that a rough surface such as sand shadows itself: looking toward a low sun
it should look dark, looking away bright. The note perturbs the normal-map normal toward the
light when the viewer looks away from it and away from the light when the viewer looks toward
it, the more the flatter the view:

    SCALE     = 1 - |dot(view, flat_normal)|        (0 within a threshold angle of the normal)
    LIGHTPROJ = light - flat_normal * dot(flat_normal, light)
    PERTURB   = strength * SCALE * LIGHTPROJ * dot(view, light) * weights

then adds PERTURB to the normal from the map and renormalizes. The scene chooses tangent or world
space, a point or directional light, the perturbation per pixel, per vertex (the note's texture
coordinate suggestion) or off, the normal from a normal map or from a height map, and the
artist weights (gloss, bump, high-pass); and issue 7's variants: the tangential view-light
product, an infinite viewer, view and light normalized per vertex only, and a fitted macro
masking-shadowing factor on the diffuse term (per vertex or per pixel).
"""
import math

from dsl import (Effect, abs_, cos, cross, dot, exp2, floor, length, log2, mat3, mat4, max_, min_, named, normalize,
                 saturate, texture, texture_bias, vec2, vec3, vec4)

TANGENT_SPACE_NORMAL = (0.0, 0.0, 1.0)
HIGHPASS_BIAS = 2.0  # the coarse normal for the high-pass weight: two mip levels down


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

    # an infinite viewer (issue 7's "global or infinite vectors"): eye_pos is the direction to the eye
    to_eye = eye_pos if scene.viewer == "infinite" else eye_pos - world.xyz
    to_light = light_pos.xyz if scene.light == "directional" else light_pos.xyz - world.xyz
    if scene.range_reduction == "vertex":
        origin = (model * vec4(0.0, 0.0, 0.0, 1.0)).xyz
        to_eye = to_eye * range_scale(eye_pos if scene.viewer == "infinite" else eye_pos - origin)
        to_light = to_light * range_scale(light_pos.xyz if scene.light == "directional" else light_pos.xyz - origin)
    to_eye, to_light = named("to_eye", to_eye), named("to_light", to_light)
    n = named("normal_ws", normalize(normal_matrix * normal))
    t = named("tangent_ws", normalize((model * vec4(tangent.xyz, 0.0)).xyz))
    b = named("bitangent_ws", cross(n, t) * tangent.w)

    if scene.space == "world":
        v.out("view_ws", to_eye)
        v.out("light_ws", to_light)
        v.out("normal_ws", n)
        v.out("tangent_ws", t)
        v.out("bitangent_ws", b)
        if scene.perturb == "per_vertex":
            v.out("perturb_ws", note_perturbation(v, normalize(to_eye), normalize(to_light), n, scene))
        return

    def to_tangent(x):  # rows of the TBN basis; left unnormalized so interpolation stays right
        return vec3(dot(t, x), dot(b, x), dot(n, x))

    view_ts = to_tangent(to_eye)
    light_ts = to_tangent(to_light)
    if scene.normalize == "per_vertex":  # cheaper fragments; the interpolated vectors come out short
        view_ts, light_ts = normalize(view_ts), normalize(light_ts)
    v.out("view_ts", view_ts)
    v.out("light_ts", light_ts)
    if scene.perturb == "per_vertex":
        flat_normal = vec3(*TANGENT_SPACE_NORMAL)
        v.out("perturb_ts", note_perturbation(v, normalize(view_ts), normalize(light_ts), flat_normal, scene))
    if scene.masking == "per_vertex":  # a smooth function of view and light: interpolates well
        v.out("masking", macro_masking(v, normalize(view_ts), normalize(light_ts)))


def range_scale(reach):
    """2^-floor(log2 |reach|) when |reach| > 1, else 1: one power of two for the whole draw (from
    uniforms only, so the host computes it), which brings a sun 100 km away to a length near 1.
    Multiplying by a power of two is exact in fp32 and the fragment stage normalizes, so the colour
    keeps every bit; only half-precision varyings, which cannot hold 1e5, see a difference."""
    return exp2(-min_(floor(log2(max_(length(reach), 1.0))), 126.0))  # 2^-126: still a normal fp32 number


def note_perturbation(stage, view, light, flat_normal, scene):
    """The note's PERTURB, before the per-pixel weights: strength * SCALE * LIGHTPROJ * dot(view, light)."""
    threshold = stage.uniform("threshold_deg", float) * (math.pi / 180.0)
    view_dot_normal = dot(view, flat_normal)
    facing = view_dot_normal if scene.front_facing_only else abs_(view_dot_normal)
    scale = named("scale", saturate(1.0 - facing / cos(threshold)))
    light_proj = named("light_proj", light - flat_normal * dot(flat_normal, light))
    # tangential: dot(v, l) - dot(v, N) * dot(l, N), the tangent-plane parts only, which is dot(v, LIGHTPROJ)
    view_light = dot(view, light_proj) if scene.view_light == "tangential" else dot(view, light)
    return named("perturb", stage.uniform("strength", float) * scale * light_proj * view_light)


def macro_masking(stage, view, light):
    """What the bumps' masking and shadowing do to the patch as a whole, as a factor on the diffuse
    term (tangent space): exp2(bias + retroreflection * (v.l - v.z l.z) / (v.z + l.z)
    - light_shadowing / l.z). The tangent-plane view-light product makes the sand brighter with
    the sun behind the eye and darker looking into it; 1 / l.z darkens a grazing sun. The three
    uniforms are fitted to the ground truth per material (`shadeonce tradeoff --fit`)."""
    facing = max_(view.z + light.z, 0.01)
    tangential = dot(view, light) - view.z * light.z
    exponent = (stage.uniform("masking_bias", float) + stage.uniform("retroreflection", float) * tangential / facing
                - stage.uniform("light_shadowing", float) / max_(light.z, 0.01))
    return named("masking", exp2(exponent))


def map_normal(f, uv, scene):
    """The tangent-space normal of the surface detail: from the normal map, or from height differences."""
    if scene.normal_source == "normal_map":
        return named("n", texture(f.texture("normal_map"), uv).xyz * 2.0 - 1.0)
    # central differences one texel apart in texture space: the same fetches in every target
    height = f.texture("height_map")
    texel = f.uniform("texel_size", vec2)
    height_scale = f.uniform("height_scale", float)
    du = vec2(texel.x, 0.0)
    dv = vec2(0.0, texel.y)
    slope_u = texture(height, uv + du).x - texture(height, uv - du).x
    slope_v = texture(height, uv + dv).x - texture(height, uv - dv).x
    return named("n", normalize(vec3(-height_scale * slope_u, -height_scale * slope_v, 1.0)))


def weights(f, uv, n, scene):
    """The artist weights of the perturbation that need textures, so stay per pixel; None if none."""
    w = None

    def times(x):
        return x if w is None else w * x

    if scene.weights.gloss:
        w = times(1.0 - texture(f.texture("gloss_map"), uv).x)
    if scene.weights.bump:
        w = times(1.0 - n.z)  # the note's 1 - normal.y, for a map whose normals point along +Z
    if scene.weights.highpass:
        coarse = texture_bias(f.texture("normal_map"), uv, HIGHPASS_BIAS).xyz * 2.0 - 1.0
        w = times(length(n - coarse))
    return w


def fragment(f, scene):
    uv = f.varying("uv", vec2)
    n = map_normal(f, uv, scene)
    if scene.space == "world":
        flat_normal = named("flat_normal", normalize(f.varying("normal_ws", vec3)))
        tangent = f.varying("tangent_ws", vec3)
        bitangent = f.varying("bitangent_ws", vec3)
        view_in, light_in = f.varying("view_ws", vec3), f.varying("light_ws", vec3)
        surface_normal = named("n_ws", tangent * n.x + bitangent * n.y + flat_normal * n.z)
    else:
        flat_normal = vec3(*TANGENT_SPACE_NORMAL)
        view_in, light_in = f.varying("view_ts", vec3), f.varying("light_ts", vec3)
        surface_normal = n
    def unit(x):  # normalize = "per_vertex": the vertex stage did, interpolation shortens them a little
        return x if scene.normalize == "per_vertex" else normalize(x)

    light = named("light", unit(light_in))  # fragment -> light

    if scene.perturb == "off":
        perturbed_normal = normalize(surface_normal)
    else:
        if scene.perturb == "per_vertex":
            perturb = f.varying("perturb_ws" if scene.space == "world" else "perturb_ts", vec3)
        else:
            view = named("view", unit(view_in))  # fragment -> eye
            perturb = note_perturbation(f, view, light, flat_normal, scene)
        w = weights(f, uv, n, scene)
        if w is not None:
            perturb = perturb * w
        perturbed_normal = normalize(surface_normal + perturb)
    perturbed_normal = named("perturbed_normal", perturbed_normal)

    albedo = named("albedo", texture(f.texture("albedo_map"), uv))
    diffuse = max_(dot(perturbed_normal, light), 0.0)
    if scene.masking == "per_vertex":
        diffuse = diffuse * f.varying("masking", float)
    elif scene.masking == "per_pixel":
        diffuse = diffuse * macro_masking(f, unit(view_in), light)
    diffuse = named("diffuse", diffuse)
    lit = albedo.rgb * (f.uniform("ambient", vec3) + f.uniform("light_color", vec3) * diffuse)
    f.out("color", vec4(lit, albedo.a))


effect = Effect("view_dependent_bump", vertex, fragment, doc=__doc__)
