// The WebGL renderer: one lit shader, a handful of unit meshes, and helpers that place them
// (boxes, capsules, path tubes, the cup, shadows). Opaque things draw first, translucent ones
// after, then the translucent arm and the markers drawn over everything. A frame's queue can
// be drawn a second time into a corner of the canvas from another camera (the inset view).

import { basis, identity, normalMatrix, perpendiculars, vec3 } from "./math.js";
import { cube, cylinder, grid, ring, sphere } from "./meshes.js";

const VERTEX = `
attribute vec3 position;
attribute vec3 normal;
uniform mat4 model;
uniform mat4 viewProjection;
uniform mat3 normalMatrix;
varying vec3 vNormal;
varying vec3 vWorld;
void main() {
  vec4 world = model * vec4(position, 1.0);
  vWorld = world.xyz;
  vNormal = normalize(normalMatrix * normal);
  gl_Position = viewProjection * world;
}`;

const FRAGMENT = `
precision mediump float;
uniform vec4 color;
uniform float unlit;
uniform vec3 eye;
varying vec3 vNormal;
varying vec3 vWorld;
void main() {
  vec3 n = normalize(vNormal);
  vec3 toEye = normalize(eye - vWorld);
  if (dot(n, toEye) < 0.0) n = -n;
  vec3 key = normalize(vec3(0.4, -0.6, 0.9));
  vec3 fill = normalize(vec3(-0.7, 0.5, 0.3));
  float hemi = 0.5 + 0.5 * n.z;
  float light = 0.32 + 0.18 * hemi + 0.45 * max(dot(n, key), 0.0) + 0.15 * max(dot(n, fill), 0.0);
  float spec = pow(max(dot(reflect(-key, n), toEye), 0.0), 24.0) * 0.18;
  vec3 lit = color.rgb * light + vec3(spec);
  gl_FragColor = vec4(mix(lit, color.rgb, unlit), color.a);
}`;

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    throw new Error("shader: " + gl.getShaderInfoLog(shader));
  }
  return shader;
}

export class Renderer {
  constructor(canvas) {
    const gl = canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL");
    this.gl = gl;
    this.canvas = canvas;
    const program = gl.createProgram();
    gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, VERTEX));
    gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
    gl.linkProgram(program);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
      throw new Error("shader link: " + gl.getProgramInfoLog(program));
    }
    this.program = program;
    this.loc = {
      position: gl.getAttribLocation(program, "position"),
      normal: gl.getAttribLocation(program, "normal"),
      model: gl.getUniformLocation(program, "model"),
      viewProjection: gl.getUniformLocation(program, "viewProjection"),
      normalMatrix: gl.getUniformLocation(program, "normalMatrix"),
      color: gl.getUniformLocation(program, "color"),
      unlit: gl.getUniformLocation(program, "unlit"),
      eye: gl.getUniformLocation(program, "eye"),
    };
    const mesh = (data, mode) => {
      const buffer = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      return { buffer, count: data.length / 6, mode: mode ?? gl.TRIANGLES };
    };
    this.meshes = {
      cube: mesh(cube()),
      tube: mesh(cylinder(14, false)),
      cup: mesh(cylinder(24, true)),
      sphere: mesh(sphere(10, 16)),
      ring: mesh(ring(0.94, 64)),
      disc: mesh(ring(0.0, 64)),
      marker: mesh(ring(0.7, 40)),
      grid: mesh(grid(24), gl.LINES),
    };
    this.queue = [];
    this.pool = [];
    this.dynamicUsed = 0;
  }

  // Starts a frame: sizes the drawing buffer to the canvas and clears it.
  begin(camera) {
    const gl = this.gl;
    const ratio = window.devicePixelRatio || 1;
    const w = Math.round(this.canvas.clientWidth * ratio);
    const h = Math.round(this.canvas.clientHeight * ratio);
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.925, 0.937, 0.953, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    this.setCamera(camera);
    this.queue = [];
    this.dynamicUsed = 0;
  }

  setCamera(camera) {
    const gl = this.gl;
    gl.useProgram(this.program);
    gl.uniformMatrix4fv(this.loc.viewProjection, false, camera.viewProjection);
    gl.uniform3fv(this.loc.eye, camera.eye());
  }

  // Queues mesh `name` (a unit mesh's name, or a mesh from `dynamic`) with model matrix
  // `model` in `color` [r, g, b, a]. `layer`: "scene"; "ghost", drawn translucent showing only
  // its front surface (the arm while a correction is in progress); "overlay", drawn last over
  // everything, in the main view only.
  add(name, model, color, unlit = 0, layer = "scene") {
    this.queue.push({ name, model, color, unlit, layer });
  }

  // A mesh made this frame (triangles, or lines with gl.LINES), valid until the next begin().
  dynamic(data, mode) {
    const gl = this.gl;
    if (this.dynamicUsed === this.pool.length) this.pool.push(gl.createBuffer());
    const buffer = this.pool[this.dynamicUsed++];
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
    return { buffer, count: data.length / 6, mode: mode ?? gl.TRIANGLES };
  }

  // Draws the queue in the main view.
  end() {
    this.drawQueue(true);
  }

  // Draws the queue again, from `camera`, into the rectangle `rect` of the canvas (CSS pixels
  // from its top left: left, top, width, height), over a background of its own.
  inset(camera, rect) {
    const gl = this.gl;
    const ratio = this.canvas.width / Math.max(1, this.canvas.clientWidth);
    const x = Math.round(rect.left * ratio);
    const y = Math.round((this.canvas.clientHeight - rect.top - rect.height) * ratio);
    const w = Math.round(rect.width * ratio), h = Math.round(rect.height * ratio);
    gl.viewport(x, y, w, h);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(x, y, w, h);
    gl.clearColor(0.965, 0.972, 0.98, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    this.setCamera(camera);
    this.drawQueue(false);
    gl.disable(gl.SCISSOR_TEST);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
  }

  // Opaque first, then translucent without depth writes, then the ghost layer (a depth pass,
  // then its colour where it is in front), then, in the main view, the overlay.
  drawQueue(main) {
    const gl = this.gl;
    const draw = (item) => {
      const mesh = typeof item.name === "string" ? this.meshes[item.name] : item.name;
      gl.bindBuffer(gl.ARRAY_BUFFER, mesh.buffer);
      gl.enableVertexAttribArray(this.loc.position);
      gl.vertexAttribPointer(this.loc.position, 3, gl.FLOAT, false, 24, 0);
      gl.enableVertexAttribArray(this.loc.normal);
      gl.vertexAttribPointer(this.loc.normal, 3, gl.FLOAT, false, 24, 12);
      gl.uniformMatrix4fv(this.loc.model, false, item.model);
      gl.uniformMatrix3fv(this.loc.normalMatrix, false, normalMatrix(item.model));
      gl.uniform4fv(this.loc.color, item.color);
      gl.uniform1f(this.loc.unlit, item.unlit);
      gl.drawArrays(mesh.mode, 0, mesh.count);
    };
    const scene = this.queue.filter((item) => item.layer === "scene");
    const ghost = this.queue.filter((item) => item.layer === "ghost");
    gl.disable(gl.BLEND);
    gl.depthMask(true);
    for (const item of scene) if (item.color[3] >= 1) draw(item);
    gl.enable(gl.BLEND);
    // The canvas stays opaque: blending keeps its alpha at 1, so what is translucent shows the
    // scene behind it, not the page.
    gl.blendFuncSeparate(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA, gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    for (const item of scene) if (item.color[3] < 1) draw(item);
    if (ghost.length) {
      gl.depthMask(true);
      gl.colorMask(false, false, false, false);
      for (const item of ghost) draw(item);
      gl.colorMask(true, true, true, true);
      gl.depthMask(false);
      gl.depthFunc(gl.LEQUAL);
      for (const item of ghost) draw(item);
      gl.depthFunc(gl.LESS);
    }
    if (main) {
      gl.disable(gl.DEPTH_TEST);
      for (const item of this.queue) if (item.layer === "overlay") draw(item);
      gl.enable(gl.DEPTH_TEST);
    }
    gl.depthMask(true);
    gl.disable(gl.BLEND);
  }

  box(centre, half, color) {
    this.add("cube", basis([half[0], 0, 0], [0, half[1], 0], [0, 0, half[2]], centre), color);
  }

  sphere(c, r, color) {
    this.add("sphere", basis([r, 0, 0], [0, r, 0], [0, 0, r], c), color);
  }

  // A cylinder of radius r from a to b (mesh `name`: tube, open; cup, closed).
  cylinder(a, b, r, color, name = "tube") {
    const d = vec3.sub(b, a);
    const length = vec3.length(d);
    if (length < 1e-9) return;
    const [u, v] = perpendiculars(vec3.scale(d, 1 / length));
    this.add(name, basis(vec3.scale(u, r), vec3.scale(v, r), d, a), color);
  }

  capsule(a, b, r, color) {
    this.cylinder(a, b, r, color);
    this.sphere(a, r, color);
    this.sphere(b, r, color);
  }

  // A flat disc (or a ring's outline) of radius r at height z around (x, y).
  disc(x, y, z, r, color, outline) {
    this.add(outline ? "ring" : "disc", basis([r, 0, 0], [0, r, 0], [0, 0, 1], [x, y, z]), color, outline ? 1 : 0);
  }

  // The floor grid, `half` metres each side of (x, y) at height z.
  grid(x, y, z, half, color) {
    this.add("grid", basis([half, 0, 0], [0, half, 0], [0, 0, 1], [x, y, z]), color, 1);
  }

  // A path through `points` drawn as a tube of radius r with a bead at every point.
  path(points, r, color, beadRadius) {
    for (let i = 0; i + 1 < points.length; i++) this.cylinder(points[i], points[i + 1], r, color);
    if (beadRadius) for (const p of points) this.sphere(p, beadRadius, color);
  }

  // The cup at the tip: a cylinder along `axis` standing on the gripper.
  cup(tip, axis, bodyColor) {
    const a = vec3.normalize(axis);
    const bottom = vec3.add(tip, vec3.scale(a, -0.035));
    const top = vec3.add(tip, vec3.scale(a, 0.055));
    this.cylinder(bottom, top, 0.038, bodyColor, "cup");
    this.disc(top[0], top[1], top[2] + 0.0005, 0.033, [0.42, 0.27, 0.16, 1], false);
  }

  // The arm at one pose (capsules [ax, ay, az, bx, by, bz, r] in world coordinates); with
  // `ghost`, translucent: only its front surface, over what it would hide.
  arm(pose, color, jointColor, ghost = false) {
    const layer = ghost ? "ghost" : "scene";
    const [body, joint] = ghost ? [[...color.slice(0, 3), 0.3], [...jointColor.slice(0, 3), 0.38]] : [color, jointColor];
    for (const c of pose.capsules) {
      const a = [c[0], c[1], c[2]], b = [c[3], c[4], c[5]];
      const r = c[6];
      const d = vec3.sub(b, a);
      const length = vec3.length(d);
      if (length >= 1e-9) {
        const [u, v] = perpendiculars(vec3.scale(d, 1 / length));
        this.add("tube", basis(vec3.scale(u, r * 0.82), vec3.scale(v, r * 0.82), d, a), body, 0, layer);
      }
      this.add("sphere", basis([r * 0.92, 0, 0], [0, r * 0.92, 0], [0, 0, r * 0.92], a), joint, 0, layer);
      this.add("sphere", basis([r * 0.82, 0, 0], [0, r * 0.82, 0], [0, 0, r * 0.82], b), body, 0, layer);
    }
  }

  // A ring of radius r around world point c facing the camera, drawn over everything (the
  // overlay layer).
  marker(c, r, color, camera) {
    const { right, up, forward } = camera.axes();
    this.add("marker", basis(vec3.scale(right, r), vec3.scale(up, r), forward, c), color, 1, "overlay");
  }

  // A flat mesh made this frame (see meshes.js: pathShadow, dropLines), unlit.
  flat(data, color, lines = false) {
    if (data.length) this.add(this.dynamic(data, lines ? this.gl.LINES : this.gl.TRIANGLES), identity(), color, 1);
  }
}
