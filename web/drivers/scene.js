// A scene document (shadeonce/packages/view.py's scene_document) decoded for drawing: attributes
// as Float32Arrays, indices as a Uint32Array, textures as RGBA8 bytes with their mip levels. Used by frame.js and inlined
// by the HTML preview.

function bytes(base64) {
  return Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
}

export function decodeScene(scene) {
  const attributes = {};
  for (const [name, values] of Object.entries(scene.mesh.attributes)) attributes[name] = new Float32Array(values);
  const images = {};
  for (const [name, image] of Object.entries(scene.images)) {
    // levels: the mip levels below level 0, where the effect samples them (a bias or a level)
    const levels = (image.levels || []).map((l) => ({ width: l.width, height: l.height, data: bytes(l.rgba) }));
    images[name] = { width: image.width, height: image.height, data: bytes(image.rgba), levels };
  }
  return {
    width: scene.width, height: scene.height, camera: scene.camera, uniforms: scene.uniforms, derived: scene.derived, images,
    mesh: { attributes, sizes: scene.mesh.sizes, indices: new Uint32Array(scene.mesh.indices) },
  };
}
