#version 330 core
// Hand-written baseline of examples/tonemap.py's fragment stage, for docs/ports.md: LearnOpenGL's
// HDR lesson (src/5.advanced_lighting/6.hdr/6.hdr.fs) written again from its mathematics, as an
// engine programmer would, with Narkowicz's ACES fit beside the lesson's two operators. OPERATOR
// picks one at compile time; left undefined it is the lesson's exposure line, the operator of the
// port's default scene. benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

#define EXPOSURE 0
#define REINHARD 1
#define ACES 2
#ifndef OPERATOR
#define OPERATOR EXPOSURE
#endif

in vec2 TexCoords;

uniform sampler2D hdrBuffer;
uniform bool hdr;
uniform float exposure;

out vec4 FragColor;

const float gamma = 2.2;

// Narkowicz's rational fit of the ACES filmic curve, for sRGB displays
vec3 acesFilm(vec3 x)
{
    return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

void main()
{
    vec3 hdrColor = texture(hdrBuffer, TexCoords).rgb;
    vec3 result = hdrColor;  // hdr off: gamma only, and what is past 1 clips
    if (hdr) {
#if OPERATOR == REINHARD
        result = hdrColor / (hdrColor + vec3(1.0));
#elif OPERATOR == ACES
        result = acesFilm(hdrColor * exposure);
#else
        result = vec3(1.0) - exp(-hdrColor * exposure);
#endif
    }
    FragColor = vec4(pow(result, vec3(1.0 / gamma)), 1.0);
}
