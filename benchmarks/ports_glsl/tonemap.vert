#version 330 core
// Hand-written baseline of examples/tonemap.py's vertex stage, for docs/ports.md: the full-screen
// pass the port adds to LearnOpenGL's HDR lesson (the quad's corners come in clip space).
// benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec2 aTexCoords;

out vec2 TexCoords;

void main()
{
    TexCoords = aTexCoords;
    gl_Position = vec4(aPos, 1.0);
}
