// Unit meshes as interleaved triangle lists: position (3) and normal (3) per vertex.
// Everything else is one of these with a model matrix.

function push(out, p, n) {
  out.push(p[0], p[1], p[2], n[0], n[1], n[2]);
}

// The cube [-1, 1]^3.
export function cube() {
  const out = [];
  const faces = [
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    [[-1, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
    [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
  ];
  for (const [n, u, v] of faces) {
    const corner = (a, b) => [n[0] + a * u[0] + b * v[0], n[1] + a * u[1] + b * v[1], n[2] + a * u[2] + b * v[2]];
    const quad = [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)];
    for (const k of [0, 1, 2, 0, 2, 3]) push(out, quad[k], n);
  }
  return new Float32Array(out);
}

// The cylinder of radius 1 along z from 0 to 1; with `caps`, closed at both ends.
export function cylinder(segments, caps) {
  const out = [];
  for (let i = 0; i < segments; i++) {
    const a0 = (2 * Math.PI * i) / segments;
    const a1 = (2 * Math.PI * (i + 1)) / segments;
    const p0 = [Math.cos(a0), Math.sin(a0)];
    const p1 = [Math.cos(a1), Math.sin(a1)];
    const n0 = [p0[0], p0[1], 0];
    const n1 = [p1[0], p1[1], 0];
    push(out, [p0[0], p0[1], 0], n0);
    push(out, [p1[0], p1[1], 0], n1);
    push(out, [p1[0], p1[1], 1], n1);
    push(out, [p0[0], p0[1], 0], n0);
    push(out, [p1[0], p1[1], 1], n1);
    push(out, [p0[0], p0[1], 1], n0);
    if (caps) {
      push(out, [0, 0, 1], [0, 0, 1]);
      push(out, [p0[0], p0[1], 1], [0, 0, 1]);
      push(out, [p1[0], p1[1], 1], [0, 0, 1]);
      push(out, [0, 0, 0], [0, 0, -1]);
      push(out, [p1[0], p1[1], 0], [0, 0, -1]);
      push(out, [p0[0], p0[1], 0], [0, 0, -1]);
    }
  }
  return new Float32Array(out);
}

// The unit sphere.
export function sphere(rings, segments) {
  const out = [];
  const at = (r, s) => {
    const theta = (Math.PI * r) / rings;
    const phi = (2 * Math.PI * s) / segments;
    return [Math.sin(theta) * Math.cos(phi), Math.sin(theta) * Math.sin(phi), Math.cos(theta)];
  };
  for (let r = 0; r < rings; r++) {
    for (let s = 0; s < segments; s++) {
      const a = at(r, s), b = at(r + 1, s), c = at(r + 1, s + 1), d = at(r, s + 1);
      push(out, a, a); push(out, b, b); push(out, c, c);
      push(out, a, a); push(out, c, c); push(out, d, d);
    }
  }
  return new Float32Array(out);
}

// The flat ring between radius `inner` and 1 in the plane z = 0 (facing +z).
export function ring(inner, segments) {
  const out = [];
  const n = [0, 0, 1];
  for (let i = 0; i < segments; i++) {
    const a0 = (2 * Math.PI * i) / segments;
    const a1 = (2 * Math.PI * (i + 1)) / segments;
    const o0 = [Math.cos(a0), Math.sin(a0), 0], o1 = [Math.cos(a1), Math.sin(a1), 0];
    const i0 = [inner * o0[0], inner * o0[1], 0], i1 = [inner * o1[0], inner * o1[1], 0];
    push(out, i0, n); push(out, o0, n); push(out, o1, n);
    push(out, i0, n); push(out, o1, n); push(out, i1, n);
  }
  return new Float32Array(out);
}

// Grid lines on z = 0 over [-1, 1]^2, `count` per side (positions only, normal up).
export function grid(count) {
  const out = [];
  for (let i = 0; i <= count; i++) {
    const t = -1 + (2 * i) / count;
    push(out, [t, -1, 0], [0, 0, 1]); push(out, [t, 1, 0], [0, 0, 1]);
    push(out, [-1, t, 0], [0, 0, 1]); push(out, [1, t, 0], [0, 0, 1]);
  }
  return new Float32Array(out);
}

// A path's shadow: its points dropped straight down onto the surface below them, drawn as a
// flat strip of half-width `half` with a disc of radius `bead` at every point. `surface(x, y)`
// is the height of the surface under (x, y); `lift` raises the shadow off it. Each segment is
// cut in pieces, each laid on the surface under its middle, so a shadow steps onto a laptop
// and off the table's edge.
export function pathShadow(points, surface, half, bead, lift) {
  const out = [];
  const up = [0, 0, 1];
  const pieces = 4;
  for (let i = 0; i + 1 < points.length; i++) {
    const [a, b] = [points[i], points[i + 1]];
    const dx = b[0] - a[0], dy = b[1] - a[1];
    const length = Math.hypot(dx, dy);
    if (length < 1e-6) continue;
    const px = (-dy / length) * half, py = (dx / length) * half;
    for (let k = 0; k < pieces; k++) {
      const s0 = k / pieces, s1 = (k + 1) / pieces;
      const x0 = a[0] + dx * s0, y0 = a[1] + dy * s0, x1 = a[0] + dx * s1, y1 = a[1] + dy * s1;
      const z = surface((x0 + x1) / 2, (y0 + y1) / 2) + lift;
      const quad = [[x0 - px, y0 - py, z], [x1 - px, y1 - py, z], [x1 + px, y1 + py, z], [x0 + px, y0 + py, z]];
      for (const j of [0, 1, 2, 0, 2, 3]) push(out, quad[j], up);
    }
  }
  if (bead) {
    const segments = 12;
    for (const p of points) {
      const z = surface(p[0], p[1]) + lift;
      for (let s = 0; s < segments; s++) {
        const a0 = (2 * Math.PI * s) / segments, a1 = (2 * Math.PI * (s + 1)) / segments;
        push(out, [p[0], p[1], z], up);
        push(out, [p[0] + bead * Math.cos(a0), p[1] + bead * Math.sin(a0), z], up);
        push(out, [p[0] + bead * Math.cos(a1), p[1] + bead * Math.sin(a1), z], up);
      }
    }
  }
  return new Float32Array(out);
}

// Vertical lines (for gl.LINES) from every point down to the surface under it.
export function dropLines(points, surface) {
  const out = [];
  const up = [0, 0, 1];
  for (const p of points) {
    push(out, p, up);
    push(out, [p[0], p[1], surface(p[0], p[1])], up);
  }
  return new Float32Array(out);
}
