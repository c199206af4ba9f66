// Validates WGSL with Dawn/Tint (npm `webgpu`, dawn.node), a second WGSL front end beside naga:
// a shader module, then a render pipeline of its vs_main and fs_main, as a browser builds them.
// Dawn's null backend: Tint's validation is the same on every backend, and lavapipe lacks a
// Vulkan feature Dawn asks for (shaderUniform*ArrayDynamicIndexing).
//
// stdin: [{"name", "code", "attributes": [{"location", "format"}], "color_targets": N}, ...]
// stdout: one JSON line per shader: {"name", "ok", "messages": [{"type", "line", "column", "message"}]}
import { create, globals } from 'webgpu';

Object.assign(globalThis, globals);
const chunks = [];
for await (const chunk of process.stdin) chunks.push(chunk);
const shaders = JSON.parse(Buffer.concat(chunks).toString('utf8'));

const gpu = create(['backend=null']);
for (const shader of shaders) {
  // a device of its own per shader: dawn.node 0.6.2 aborts (futex/mutex errors) when one device
  // builds pipelines of several modules in a row
  const adapter = await gpu.requestAdapter();
  if (!adapter) {
    console.error('dawn_validate: Dawn found no adapter, not even its null backend');
    process.exit(2);
  }
  const device = await adapter.requestDevice();
  device.pushErrorScope('validation');
  const module = device.createShaderModule({ code: shader.code });
  const info = await module.getCompilationInfo();
  const moduleError = await device.popErrorScope();
  const messages = info.messages.map((m) => ({ type: m.type, line: m.lineNum, column: m.linePos, message: m.message }));
  let ok = !moduleError && !messages.some((m) => m.type === 'error');
  if (ok) {
    device.pushErrorScope('validation');
    device.createRenderPipeline({
      layout: 'auto',
      vertex: {
        module, entryPoint: 'vs_main',
        buffers: shader.attributes.map((a) => ({
          arrayStride: 16, attributes: [{ shaderLocation: a.location, format: a.format, offset: 0 }],
        })),
      },
      fragment: {
        module, entryPoint: 'fs_main',
        targets: Array.from({ length: shader.color_targets }, () => ({ format: 'rgba8unorm' })),
      },
    });
    const pipelineError = await device.popErrorScope();
    if (pipelineError) {
      ok = false;
      messages.push({ type: 'error', line: 0, column: 0, message: pipelineError.message });
    }
  } else if (moduleError && !messages.length) {
    messages.push({ type: 'error', line: 0, column: 0, message: moduleError.message });
  }
  console.log(JSON.stringify({ name: shader.name, ok, messages }));
  device.destroy();
}
process.exit(0);
