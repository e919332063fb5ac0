// Cameras: a test view's pinhole intrinsics and world-to-camera pose (OpenCV axes: x right, y down,
// z forward, as the rasterizer) as a three.js camera (y up, looking down -z), and back.
import * as THREE from 'three';

const FLIP = new THREE.Matrix4().makeScale(1, -1, -1);

export function projectionOf(view, near, far) {
  const { width: w, height: h, fx, fy, cx, cy } = view;
  return new THREE.Matrix4().set(
    2 * fx / w, 0, 1 - 2 * cx / w, 0,
    0, 2 * fy / h, 2 * cy / h - 1, 0,
    0, 0, -(far + near) / (far - near), -2 * far * near / (far - near),
    0, 0, -1, 0);
}

export function applyView(camera, view, near, far) {
  const R = view.R, t = view.t;
  const worldToCv = new THREE.Matrix4().set(
    R[0], R[1], R[2], t[0], R[3], R[4], R[5], t[1], R[6], R[7], R[8], t[2], 0, 0, 0, 1);
  const worldToThree = FLIP.clone().multiply(worldToCv);
  const m = worldToThree.invert();
  m.decompose(camera.position, camera.quaternion, camera.scale);
  camera.up.set(-R[3], -R[4], -R[5]);  // the view's up: minus its y axis, in world coordinates
  setIntrinsics(camera, view, near, far);
  camera.updateMatrixWorld(true);
}

export function setIntrinsics(camera, view, near, far) {
  camera.near = near;
  camera.far = far;
  camera.fov = 2 * Math.atan(view.height / (2 * view.fy)) * 180 / Math.PI;
  camera.aspect = view.width / view.height;
  camera.projectionMatrix.copy(projectionOf(view, near, far));
  camera.projectionMatrixInverse.copy(camera.projectionMatrix).invert();
}

// The three.js camera's pose in the rasterizer's convention, with `view`'s intrinsics.
export function rasterCamera(camera, view) {
  camera.updateMatrixWorld(true);
  const m = FLIP.clone().multiply(camera.matrixWorldInverse).elements;  // column-major
  return {
    R: [m[0], m[4], m[8], m[1], m[5], m[9], m[2], m[6], m[10]],
    t: [m[12], m[13], m[14]],
    fx: view.fx, fy: view.fy, cx: view.cx, cy: view.cy, width: view.width, height: view.height,
  };
}
