// The browser test's driver: for each case of ?cases=FILE.json it draws one frame on its own
// canvas through one path (the webgpu or three package's tested snippet, or raw WebGL2 on the
// glsl_es files), reads the canvas back through a 2D canvas, and POSTs every case's RGBA8
// pixels (base64, row 0 on top) to /result. An exception anywhere is POSTed to /error.
//
// A case: {"id", "path": "webgpu" | "three" | "webgl2", "snippet": module URL (webgpu, three),
// "shaders": {"vertex", "fragment"} and "bindings" (webgl2), "scene": scene URL}. A scene:
// {"width", "height", "camera": {"position", "target", "up", "fov", "near", "far"}, "mesh": {"attributes": {name: [numbers]}, "sizes": {name: k}, "indices"},
// "images": {name: {"width", "height", "rgba": base64}}, "uniforms": {name: value}, "derived":
// {name: value}} with matrices column-major; raw WebGL2 takes the derived values from Python.

function bytes(base64) {
  return Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
}

function base64(data) {
  let text = '';
  for (let i = 0; i < data.length; i += 0x8000) text += String.fromCharCode(...data.subarray(i, i + 0x8000));
  return btoa(text);
}

async function loadScene(url) {
  const scene = await (await fetch(url)).json();
  const attributes = {};
  for (const [name, values] of Object.entries(scene.mesh.attributes)) attributes[name] = new Float32Array(values);
  const images = {};
  for (const [name, image] of Object.entries(scene.images)) {
    images[name] = { width: image.width, height: image.height, data: bytes(image.rgba) };
  }
  return {
    width: scene.width, height: scene.height, camera: scene.camera, uniforms: scene.uniforms, derived: scene.derived, images,
    mesh: { attributes, sizes: scene.mesh.sizes, indices: new Uint32Array(scene.mesh.indices) },
  };
}

function readBack(canvas) {
  const copy = document.createElement('canvas');
  copy.width = canvas.width;
  copy.height = canvas.height;
  const context = copy.getContext('2d');
  context.drawImage(canvas, 0, 0);
  return context.getImageData(0, 0, canvas.width, canvas.height).data;
}

// Chromium's 2D canvas cannot read a WebGPU canvas on SwiftShader ("uninitialized SharedImage"),
// and the frame's texture is gone once the page presents it. So the page watches the contexts a
// snippet configures (adding COPY_SRC to their usage) and, right after each queue submission,
// copies each watched canvas's current texture into a buffer, read once the snippet is done.
const watched = [];
const configure = GPUCanvasContext.prototype.configure;
GPUCanvasContext.prototype.configure = function (options) {
  const watch = { device: options.device, format: options.format, texture: null, copy: null };
  this.canvas.shadeonceWebGPU = watch;
  watched.push(watch);
  return configure.call(this, { ...options, usage: (options.usage ?? GPUTextureUsage.RENDER_ATTACHMENT) | GPUTextureUsage.COPY_SRC });
};
const getCurrentTexture = GPUCanvasContext.prototype.getCurrentTexture;
GPUCanvasContext.prototype.getCurrentTexture = function () {
  const texture = getCurrentTexture.call(this);
  if (this.canvas.shadeonceWebGPU) this.canvas.shadeonceWebGPU.texture = texture;
  return texture;
};
const submit = GPUQueue.prototype.submit;
GPUQueue.prototype.submit = function (buffers) {
  submit.call(this, buffers);
  for (const watch of watched) {
    if (!watch.texture || watch.device.queue !== this) continue;
    const { width, height } = watch.texture;
    const bytesPerRow = Math.ceil((4 * width) / 256) * 256;
    const buffer = watch.device.createBuffer({ size: bytesPerRow * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    const encoder = watch.device.createCommandEncoder();
    encoder.copyTextureToBuffer({ texture: watch.texture }, { buffer, bytesPerRow }, [width, height]);
    submit.call(this, [encoder.finish()]);
    watch.copy = { buffer, bytesPerRow, width, height };
    watch.texture = null;
  }
};

async function readWebGPU({ format, copy }) {
  if (!copy) throw new Error('the WebGPU snippet submitted nothing that drew to its canvas');
  const { buffer, bytesPerRow, width, height } = copy;
  await buffer.mapAsync(GPUMapMode.READ);
  const rows = new Uint8Array(buffer.getMappedRange());
  const pixels = new Uint8ClampedArray(4 * width * height);
  const bgra = format.startsWith('bgra');
  for (let y = 0; y < height; y++) {
    for (let x = 0; x < width; x++) {
      const from = y * bytesPerRow + 4 * x;
      const to = 4 * (y * width + x);
      pixels[to] = rows[from + (bgra ? 2 : 0)];
      pixels[to + 1] = rows[from + 1];
      pixels[to + 2] = rows[from + (bgra ? 0 : 2)];
      pixels[to + 3] = rows[from + 3];
    }
  }
  buffer.unmap();
  return pixels;
}

// raw WebGL2: the glsl_es files as emitted, attributes and uniforms by the reflection's names
function webgl2(canvas, scene, shaders, bindings) {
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
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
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

async function runCase(spec) {
  const scene = await loadScene(spec.scene);
  const canvas = document.createElement('canvas');
  canvas.width = scene.width;
  canvas.height = scene.height;
  document.body.appendChild(canvas);
  if (spec.path === 'webgl2') {
    webgl2(canvas, scene, spec.shaders, spec.bindings);
  } else {
    const snippet = await import(spec.snippet);
    await snippet.run({ canvas, ...scene });
  }
  const pixels = canvas.shadeonceWebGPU ? await readWebGPU(canvas.shadeonceWebGPU) : readBack(canvas);
  return { id: spec.id, width: canvas.width, height: canvas.height, rgba: base64(pixels) };
}

async function main() {
  const cases = await (await fetch(new URLSearchParams(location.search).get('cases'))).json();
  const results = [];
  for (const spec of cases) {
    try {
      results.push(await runCase(spec));
    } catch (error) {
      results.push({ id: spec.id, error: `${error && error.message ? error.message : error}` });
    }
  }
  await fetch('/result', { method: 'POST', body: JSON.stringify(results) });
}

window.addEventListener('error', (event) => fetch('/error', { method: 'POST', body: `${event.message} (${event.filename}:${event.lineno})` }));
window.addEventListener('unhandledrejection', (event) => fetch('/error', { method: 'POST', body: `${event.reason}` }));
main().catch((error) => fetch('/error', { method: 'POST', body: `${error && error.stack ? error.stack : error}` }));
