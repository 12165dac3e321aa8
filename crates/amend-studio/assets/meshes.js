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
