// The desktop view: the same orthographic camera as vr_sync's Exudyn window (ViewConfig):
// a scene point p (MBS frame) shows at screen q = R^T p - center, |q_y| <= zoom over the height.
import * as THREE from "three";

/** An orthographic camera placed in the MBS frame (add it to the group that holds that frame). */
export function desktopCamera(view, aspect) {
  const depth = view.max_scene_size_m;
  const camera = new THREE.OrthographicCamera(
    -view.zoom_m * aspect, view.zoom_m * aspect, view.zoom_m, -view.zoom_m, 0.01, 2 * depth);
  const R = view.rotation; // row-major; its columns are the screen axes in the MBS frame
  const c = view.center_m;
  const q = [c[0], c[1], c[2] + depth];
  const p = [0, 1, 2].map((i) => R[3 * i] * q[0] + R[3 * i + 1] * q[1] + R[3 * i + 2] * q[2]);
  camera.matrixAutoUpdate = false;
  camera.matrix.set(R[0], R[1], R[2], p[0], R[3], R[4], R[5], p[1], R[6], R[7], R[8], p[2],
    0, 0, 0, 1);
  return camera;
}

export function setAspect(camera, view, aspect) {
  camera.left = -view.zoom_m * aspect;
  camera.right = view.zoom_m * aspect;
  camera.updateProjectionMatrix();
}
