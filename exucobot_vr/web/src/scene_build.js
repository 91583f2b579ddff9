// The scene message's items (exucobot_vr/web/scene_export.py) as three.js objects, each in
// its own (body or ground) frame; the per-frame poses move them.
import * as THREE from "three";

// Exudyn's colours are sRGB values (as shown on screen); three.js lights in linear RGB
const srgb = (r, g, b) => new THREE.Color().setRGB(r, g, b, THREE.SRGBColorSpace);

function srgbToLinear(c) {
  return c < 0.04045 ? c * 0.0773993808 : Math.pow(c * 0.9478672986 + 0.0521327014, 2.4);
}

function linearColours(colours) {
  const out = new Float32Array(colours.length);
  for (let i = 0; i < colours.length; i++) {
    out[i] = i % 4 === 3 ? colours[i] : srgbToLinear(colours[i]);
  }
  return out;
}

function meshOf(p) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(p.positions, 3));
  geometry.setAttribute("color", new THREE.BufferAttribute(linearColours(p.colors), 4));
  geometry.setIndex(p.indices);
  if (p.normals.length === p.positions.length) {
    geometry.setAttribute("normal", new THREE.Float32BufferAttribute(p.normals, 3));
  } else {
    geometry.computeVertexNormals();
  }
  let minAlpha = 1;
  for (let i = 3; i < p.colors.length; i += 4) minAlpha = Math.min(minAlpha, p.colors[i]);
  const material = new THREE.MeshLambertMaterial({
    vertexColors: true, side: THREE.DoubleSide,
    transparent: minAlpha < 1, opacity: 1, depthWrite: minAlpha >= 1,
  });
  return new THREE.Mesh(geometry, material);
}

function spheresOf(p) {
  const group = new THREE.Group();
  for (let i = 0; i < p.radii.length; i++) {
    const [r, g, b, a] = p.colors.slice(4 * i, 4 * i + 4);
    const material = new THREE.MeshLambertMaterial({
      color: srgb(r, g, b), transparent: a < 1, opacity: a,
    });
    const sphere = new THREE.Mesh(new THREE.SphereGeometry(p.radii[i], 32, 16), material);
    sphere.position.fromArray(p.centers, 3 * i);
    group.add(sphere);
  }
  return group;
}

function lineOf(p) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(p.points, 3));
  const [r, g, b] = p.color;
  return new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: srgb(r, g, b) }));
}

const BUILDERS = { mesh: meshOf, spheres: spheresOf, line: lineOf };

/** {name: THREE.Group} for the scene message's items, added to `parent` (hidden until posed). */
export function buildItems(items, parent) {
  const groups = {};
  for (const item of items) {
    const group = new THREE.Group();
    group.name = item.name;
    group.matrixAutoUpdate = false;
    group.visible = false;
    for (const primitive of item.primitives) {
      const build = BUILDERS[primitive.kind];
      if (build) group.add(build(primitive));
    }
    parent.add(group);
    groups[item.name] = group;
  }
  return groups;
}

/** A pose of the protocol (rotation row-major, translation m) into `matrix`. */
export function setPose(matrix, pose) {
  const [r00, r01, r02, r10, r11, r12, r20, r21, r22, x, y, z] = pose;
  matrix.set(r00, r01, r02, x, r10, r11, r12, y, r20, r21, r22, z, 0, 0, 0, 1);
  return matrix;
}
