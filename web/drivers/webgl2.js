// Raw WebGL2 on an effect's glsl_es files as emitted: attributes, uniforms and texture units by the
// reflection's names, RGBA8 textures sampled bilinearly with repeat wrapping, linearly between mip
// levels where the scene gives them (the interpreter's rules), one indexed draw. Used by the
// browser test (frame.js) and the HTML preview, which inlines it. scene: as scene.js decodes it;
// shaders: {vertex, fragment} texts; bindings: {vertex, fragment} reflection.
export function drawWebGL2(canvas, scene, shaders, bindings) {
  const gl = canvas.getContext('webgl2', { antialias: false });
  if (!gl) throw new Error('webgl2: no WebGL2 context');
  const compile = (kind, text, name) => {
    const shader = gl.createShader(kind);
    gl.shaderSource(shader, text);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(`webgl2: ${name}: ${gl.getShaderInfoLog(shader)}`);
    return shader;
  };
  const program = gl.createProgram();
  gl.attachShader(program, compile(gl.VERTEX_SHADER, shaders.vertex, 'vertex shader'));
  gl.attachShader(program, compile(gl.FRAGMENT_SHADER, shaders.fragment, 'fragment shader'));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(`webgl2: link: ${gl.getProgramInfoLog(program)}`);
  gl.useProgram(program);
  gl.bindVertexArray(gl.createVertexArray());
  for (const input of bindings.vertex.inputs) {
    const location = gl.getAttribLocation(program, input.final_name);
    if (location < 0) continue;
    const buffer = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.bufferData(gl.ARRAY_BUFFER, scene.mesh.attributes[input.name], gl.STATIC_DRAW);
    gl.enableVertexAttribArray(location);
    gl.vertexAttribPointer(location, scene.mesh.sizes[input.name], gl.FLOAT, false, 0, 0);
  }
  for (const stage of [bindings.vertex, bindings.fragment]) {
    for (const u of stage.uniforms) {
      const location = gl.getUniformLocation(program, u.final_name);
      const value = u.name in scene.uniforms ? scene.uniforms[u.name] : scene.derived[u.name];
      if (location === null) continue;
      if (u.type === 'float') gl.uniform1f(location, value);
      else if (u.type === 'mat4') gl.uniformMatrix4fv(location, false, value);
      else if (u.type === 'mat3') gl.uniformMatrix3fv(location, false, value);
      else gl[`uniform${u.type.slice(-1)}fv`](location, value);
    }
    for (const t of stage.textures) {
      const image = scene.images[t.name];
      gl.activeTexture(gl.TEXTURE0 + t.unit);
      gl.bindTexture(gl.TEXTURE_2D, gl.createTexture());
      gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, image.width, image.height, 0, gl.RGBA, gl.UNSIGNED_BYTE, image.data);
      image.levels.forEach((level, i) => {
        gl.texImage2D(gl.TEXTURE_2D, i + 1, gl.RGBA8, level.width, level.height, 0, gl.RGBA, gl.UNSIGNED_BYTE, level.data);
      });
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, image.levels.length);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, image.levels.length ? gl.LINEAR_MIPMAP_LINEAR : gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
      const location = gl.getUniformLocation(program, t.final_name);
      if (location !== null) gl.uniform1i(location, t.unit);
    }
  }
  const index = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, index);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, scene.mesh.indices, gl.STATIC_DRAW);
  gl.viewport(0, 0, canvas.width, canvas.height);
  gl.clearColor(0, 0, 0, 1);
  gl.clear(gl.COLOR_BUFFER_BIT);
  gl.drawElements(gl.TRIANGLES, scene.mesh.indices.length, gl.UNSIGNED_INT, 0);
  const error = gl.getError();
  if (error !== gl.NO_ERROR) throw new Error(`webgl2: GL error 0x${error.toString(16)}`);
}
