// Reading a WebGPU canvas back, for the browser test (frame.js) and the HTML preview's self-check.
//
// Chromium's 2D canvas cannot read a WebGPU canvas on SwiftShader ("uninitialized SharedImage"),
// and the frame's texture is gone once the page presents it. So watchWebGPU() makes the page watch
// every context it configures (adding COPY_SRC to their usage) and, right after each queue
// submission, copy each watched canvas's current texture into a buffer; readWebGPU(canvas) reads
// the last copy as RGBA8, row 0 on top.
const watched = [];

export function watchWebGPU() {
  const configure = GPUCanvasContext.prototype.configure;
  GPUCanvasContext.prototype.configure = function (options) {
    const watch = { device: options.device, format: options.format, texture: null, copy: null };
    this.canvas.shadeonceWebGPU = watch;
    watched.push(watch);
    const usage = (options.usage ?? GPUTextureUsage.RENDER_ATTACHMENT) | GPUTextureUsage.COPY_SRC;
    return configure.call(this, { ...options, usage });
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
      const buffer = watch.device.createBuffer({
        size: bytesPerRow * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ,
      });
      const encoder = watch.device.createCommandEncoder();
      encoder.copyTextureToBuffer({ texture: watch.texture }, { buffer, bytesPerRow }, [width, height]);
      submit.call(this, [encoder.finish()]);
      watch.copy = { buffer, bytesPerRow, width, height };
      watch.texture = null;
    }
  };
}

export async function readWebGPU(canvas) {
  const watch = canvas.shadeonceWebGPU;
  if (!watch || !watch.copy) throw new Error('the WebGPU code submitted nothing that drew to its canvas');
  const { buffer, bytesPerRow, width, height } = watch.copy;
  await buffer.mapAsync(GPUMapMode.READ);
  const rows = new Uint8Array(buffer.getMappedRange());
  const pixels = new Uint8ClampedArray(4 * width * height);
  const bgra = watch.format.startsWith('bgra');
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

// a WebGL or 2D canvas: through a 2D canvas, right after drawing (no preserveDrawingBuffer needed)
export function readCanvas(canvas) {
  const copy = document.createElement('canvas');
  copy.width = canvas.width;
  copy.height = canvas.height;
  const context = copy.getContext('2d');
  context.drawImage(canvas, 0, 0);
  return context.getImageData(0, 0, canvas.width, canvas.height).data;
}

// pixels as base64, for a POST
export function base64(data) {
  let text = '';
  for (let i = 0; i < data.length; i += 0x8000) text += String.fromCharCode(...data.subarray(i, i + 0x8000));
  return btoa(text);
}
