// An orbit camera around a target point, z up: yaw about z, pitch above the horizon,
// distance. It turns screen pixels into rays and world points into screen pixels.

import { invert, lookAt, multiply, perspective, transformPoint, vec3 } from "./math.js";

export class OrbitCamera {
  constructor() {
    this.target = [-0.35, 0.0, 0.2];
    this.yaw = -2.2;
    this.pitch = 0.55;
    this.distance = 2.3;
    this.fovy = (40 * Math.PI) / 180;
    this.width = 1;
    this.height = 1;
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

  // Called every frame: the matrices are rebuilt only when the size changed.
  resize(width, height) {
    const [w, h] = [Math.max(1, width), Math.max(1, height)];
    if (w === this.width && h === this.height) return;
    this.width = w;
    this.height = h;
    this.update();
  }

  update() {
    this.view = lookAt(this.eye(), this.target, [0, 0, 1]);
    this.projection = perspective(this.fovy, this.width / this.height, 0.02, 20);
    this.viewProjection = multiply(this.projection, this.view);
    this.inverse = invert(this.viewProjection);
  }

  orbit(dx, dy) {
    this.yaw -= dx * 0.008;
    this.pitch = Math.min(1.45, Math.max(-0.2, this.pitch + dy * 0.008));
    this.update();
  }

  zoom(factor) {
    this.distance = Math.min(8, Math.max(0.4, this.distance * factor));
    this.update();
  }

  pan(dx, dy) {
    const forward = vec3.normalize(vec3.sub(this.target, this.eye()));
    const right = vec3.normalize(vec3.cross(forward, [0, 0, 1]));
    const up = vec3.cross(right, forward);
    const s = (this.distance * 1.6) / this.height;
    this.target = vec3.add(this.target, vec3.add(vec3.scale(right, -dx * s), vec3.scale(up, dy * s)));
    this.update();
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

// Where ray meets the plane through `point` with normal `normal` (null if parallel or behind).
export function intersectPlane(ray, point, normal) {
  const denominator = vec3.dot(ray.direction, normal);
  if (Math.abs(denominator) < 1e-6) return null;
  const t = vec3.dot(vec3.sub(point, ray.origin), normal) / denominator;
  if (t <= 0) return null;
  return vec3.add(ray.origin, vec3.scale(ray.direction, t));
}
