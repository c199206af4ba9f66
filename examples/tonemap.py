"""HDR tone mapping: a port of LearnOpenGL's lesson (src/5.advanced_lighting/6.hdr/6.hdr.fs), with
Krzysztof Narkowicz's fit of the ACES filmic curve, and a full-screen vertex stage of our own.

With `hdr` on, the colour of the HDR buffer is mapped to [0, 1] and gamma corrected (2.2); off,
it is only gamma corrected (and clips). The operator is a scene setting:

    exposure   1 - exp(-colour * exposure)                    the lesson's (the default)
    reinhard   colour / (colour + 1)                          the lesson's other line
    aces       saturate(x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)),  x = colour * exposure

The interface is the original's: attributes aPos, aTexCoords; uniforms hdr (bool), exposure;
texture hdrBuffer; output FragColor. A scene chooses the operator:

    [settings]
    operator = "aces"
"""
from dsl import Effect, Setting, cond, exp, pow_, saturate, texture, vec2, vec3, vec4

GAMMA = 2.2


def vertex(v, scene):
    v.out("TexCoords", v.attribute("aTexCoords", vec2, kind="texcoord"))
    v.position(vec4(v.attribute("aPos", vec3, range=(-1.0, 1.0)), 1.0))


def aces(x):
    """Narkowicz's rational fit of the ACES reference rendering transform, for sRGB displays."""
    return saturate(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14))


def fragment(f, scene):
    hdr = f.uniform("hdr", bool)
    exposure = f.uniform("exposure", float, range=(0.0, 100.0), typical=(0.0, 5.0))
    hdr_color = texture(f.texture("hdrBuffer"), f.varying("TexCoords", vec2, kind="texcoord")).rgb

    def mapped():
        if scene.operator == "reinhard":
            return hdr_color / (hdr_color + vec3(1.0))
        if scene.operator == "aces":
            return aces(hdr_color * exposure)
        return vec3(1.0) - exp(-hdr_color * exposure)

    result = cond(hdr, mapped, lambda: hdr_color)
    f.out("FragColor", vec4(pow_(result, vec3(1.0 / GAMMA)), 1.0))


SETTINGS = {"operator": Setting("exposure", ("exposure", "reinhard", "aces"))}

effect = Effect("tonemap", vertex, fragment, doc=__doc__, settings=SETTINGS)
