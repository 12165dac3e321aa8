// An orbit camera around a target point, z up: yaw about z, pitch above the horizon,
// distance. It turns screen pixels into rays and world points into screen pixels. It draws in
// perspective, or orthographically for the top and side views (`fit`), where a point and its
// drop to the table line up exactly and sizes do not depend on depth.

import { invert, lookAt, multiply, orthographic, perspective, transformPoint, vec3 } from "./math.js";

// Where the eye sits in an orthographic view: far enough to have the whole scene in front.
const ORTHO_DISTANCE = 4;
const TOP = Math.PI / 2;

export class OrbitCamera {
  constructor() {
    this.fovy = (40 * Math.PI) / 180;
    this.width = 1;
    this.height = 1;
    this.reset();
  }

  // The page's first view: a perspective from the front left, above the table.
  reset() {
    this.target = [-0.35, 0.0, 0.2];
    this.yaw = -2.2;
    this.pitch = 0.55;
    this.distance = 2.3;
    this.ortho = false;
    this.halfHeight = 1;
    this.preset = "default";
    this.update();
  }

  eye() {
    const c = Math.cos(this.pitch);
    return [
      this.target[0] + this.distance * c * Math.cos(this.yaw),
      this.target[1] + this.distance * c * Math.sin(this.yaw),
      this.target[2] + this.distance * Math.sin(this.pitch),
    ];
  }

  // The camera's axes: right and up on the screen, forward into it. Defined looking straight
  // down too (the top view), where "up" is the horizontal direction the camera faces.
  axes() {
    const [cy, sy] = [Math.cos(this.yaw), Math.sin(this.yaw)];
    const [cp, sp] = [Math.cos(this.pitch), Math.sin(this.pitch)];
    return {
      right: [-sy, cy, 0],
      up: [-cy * sp, -sy * sp, cp],
      forward: [-cy * cp, -sy * cp, -sp],
      // Horizontal, away from the camera.
      away: [-cy, -sy, 0],
    };
  }

  // Called every frame: the matrices are rebuilt only when the size changed.
  resize(width, height) {
    const [w, h] = [Math.max(1, width), Math.max(1, height)];
    if (w === this.width && h === this.height) return;
    this.width = w;
    this.height = h;
    this.update();
  }

  update() {
    this.view = lookAt(this.eye(), this.target, this.axes().up);
    const aspect = this.width / this.height;
    this.projection = this.ortho
      ? orthographic(this.halfHeight * aspect, this.halfHeight, 0.02, 20)
      : perspective(this.fovy, aspect, 0.02, 20);
    this.viewProjection = multiply(this.projection, this.view);
    this.inverse = invert(this.viewProjection);
  }

  // Leaves an orthographic view for the perspective one that frames the target alike.
  perspectiveFromHere() {
    if (!this.ortho) return;
    this.ortho = false;
    this.distance = Math.min(8, Math.max(0.4, this.halfHeight / Math.tan(this.fovy / 2)));
  }

  orbit(dx, dy) {
    this.perspectiveFromHere();
    this.preset = "free";
    this.yaw -= dx * 0.008;
    this.pitch = Math.min(TOP, Math.max(-0.2, this.pitch + dy * 0.008));
    this.update();
  }

  zoom(factor) {
    if (this.ortho) this.halfHeight = Math.min(4, Math.max(0.1, this.halfHeight * factor));
    else this.distance = Math.min(8, Math.max(0.4, this.distance * factor));
    this.update();
  }

  pan(dx, dy) {
    const { right, up } = this.axes();
    const s = this.ortho ? (2 * this.halfHeight) / this.height : (this.distance * 1.6) / this.height;
    this.target = vec3.add(this.target, vec3.add(vec3.scale(right, -dx * s), vec3.scale(up, dy * s)));
    this.update();
  }

  // Metres per screen pixel at world point p (in the plane facing the camera through p).
  metresPerPixel(p) {
    if (this.ortho) return (2 * this.halfHeight) / this.height;
    const depth = Math.max(0.05, vec3.dot(vec3.sub(p, this.eye()), this.axes().forward));
    return (2 * depth * Math.tan(this.fovy / 2)) / this.height;
  }

  // An orthographic view from `yaw` and `pitch` that frames `points` with a margin.
  fit(points, yaw, pitch, margin = 1.12) {
    this.yaw = yaw;
    this.pitch = pitch;
    const { right, up, forward } = this.axes();
    const range = (axis) => {
      const d = points.map((p) => vec3.dot(p, axis));
      return [Math.min(...d), Math.max(...d)];
    };
    const [r0, r1] = range(right), [u0, u1] = range(up), [f0, f1] = range(forward);
    const aspect = this.width / this.height;
    this.halfHeight = Math.max(0.1, Math.max((u1 - u0) / 2, (r1 - r0) / 2 / aspect) * margin);
    this.target = vec3.add(vec3.add(vec3.scale(right, (r0 + r1) / 2), vec3.scale(up, (u0 + u1) / 2)), vec3.scale(forward, (f0 + f1) / 2));
    this.distance = ORTHO_DISTANCE;
    this.ortho = true;
    this.update();
  }

  // What a test needs to know of the view.
  snapshot() {
    return { preset: this.preset, yaw: this.yaw, pitch: this.pitch, distance: this.distance, ortho: this.ortho, halfHeight: this.halfHeight, target: this.target.slice() };
  }

  // Screen position (CSS pixels in the canvas) and depth of world point p.
  project(p) {
    const [x, y, z, w] = transformPoint(this.viewProjection, p);
    return [((x + 1) / 2) * this.width, ((1 - y) / 2) * this.height, z, w];
  }

  // The ray through canvas pixel (x, y): origin and unit direction.
  ray(x, y) {
    const nx = (2 * x) / this.width - 1;
    const ny = 1 - (2 * y) / this.height;
    const near = transformPoint(this.inverse, [nx, ny, -1]);
    const far = transformPoint(this.inverse, [nx, ny, 1]);
    const origin = [near[0], near[1], near[2]];
    return { origin, direction: vec3.normalize(vec3.sub([far[0], far[1], far[2]], origin)) };
  }
}

export const TOP_PITCH = TOP;

// Where ray meets the plane through `point` with normal `normal` (null if parallel or behind).
export function intersectPlane(ray, point, normal) {
  const denominator = vec3.dot(ray.direction, normal);
  if (Math.abs(denominator) < 1e-6) return null;
  const t = vec3.dot(vec3.sub(point, ray.origin), normal) / denominator;
  if (t <= 0) return null;
  return vec3.add(ray.origin, vec3.scale(ray.direction, t));
}

// The height s above `point` of the point of the vertical line through `point` closest to
// the ray; null when the ray is within about 8 degrees of vertical (the line is then seen
// end-on and the closest point is ill-defined).
export function closestOnVertical(ray, point) {
  const d = ray.direction;
  const w = vec3.sub(point, ray.origin);
  const denominator = 1 - d[2] * d[2];
  if (denominator < 0.02) return null;
  return (d[2] * vec3.dot(d, w) - w[2]) / denominator;
}
