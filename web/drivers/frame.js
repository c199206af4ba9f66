// The browser test's driver: for each case of ?cases=FILE.json it draws one frame on its own
// canvas through one path (the webgpu or three package's tested snippet, or raw WebGL2 on the
// glsl_es files), reads the canvas back (readback.js), and POSTs every case's RGBA8
// pixels (base64, row 0 on top) to /result. An exception anywhere is POSTed to /error.
//
// A case: {"id", "path": "webgpu" | "three" | "webgl2", "snippet": module URL (webgpu, three),
// "shaders": {"vertex", "fragment"} and "bindings" (webgl2), "scene": scene URL}. A scene:
// {"width", "height", "camera": {"position", "target", "up", "fov", "near", "far"}, "mesh":
// {"attributes": {name: [numbers]}, "sizes": {name: k}, "indices"}, "images": {name: {"width",
// "height", "rgba": base64}}, "uniforms": {name: value}, "derived": {name: value}} with matrices
// column-major; raw WebGL2 takes the derived values from Python.

import { decodeScene } from './scene.js';
import { base64, readCanvas, readWebGPU, watchWebGPU } from './readback.js';
import { drawWebGL2 } from './webgl2.js';

watchWebGPU();

async function loadScene(url) {
  return decodeScene(await (await fetch(url)).json());
}

async function runCase(spec) {
  const scene = await loadScene(spec.scene);
  const canvas = document.createElement('canvas');
  canvas.width = scene.width;
  canvas.height = scene.height;
  document.body.appendChild(canvas);
  if (spec.path === 'webgl2') {
    drawWebGL2(canvas, scene, spec.shaders, spec.bindings);
  } else {
    const snippet = await import(spec.snippet);
    await snippet.run({ canvas, ...scene });
  }
  const pixels = canvas.shadeonceWebGPU ? await readWebGPU(canvas) : readCanvas(canvas);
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
