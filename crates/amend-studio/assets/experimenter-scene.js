// The experimenter's small 3D view of a session, read-only: the participant's scene, the
// plan (blue; the goal, green, while it is shown), the correction being rated (orange), the
// arm at the plan's start, and the cup where the participant last dragged it (yellow, with a
// line to the waypoint it moves). Drawn with the participant page's renderer and camera; the
// camera is fixed (it is a glance, not a tool).

import { OrbitCamera } from "./camera.js";
import { Renderer } from "./renderer.js";

// The participant page's palette (main.js), for the things drawn here.
const COLORS = {
  table: [0.85, 0.78, 0.65, 1],
  laptop: [0.25, 0.28, 0.33, 1],
  laptopZone: [0.86, 0.3, 0.24, 1],
  object: [0.55, 0.6, 0.68, 1],
  base: [0.22, 0.24, 0.28, 1],
  arm: [0.36, 0.4, 0.46, 1],
  joint: [0.2, 0.22, 0.26, 1],
  plan: [0.16, 0.42, 0.86, 1],
  goal: [0.16, 0.62, 0.33, 0.55],
  corrected: [0.95, 0.5, 0.1, 1],
  cup: [0.97, 0.97, 0.96, 1],
  dragged: [1.0, 0.78, 0.1, 1],
};

export class LiveScene {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new Renderer(canvas);
    this.camera = new OrbitCamera();
    // The page's first view, from a little farther: the small canvas shows the whole table.
    this.camera.distance *= 1.15;
    this.camera.update();
  }

  // Draws `view` (the participant's session view) and `drag` (the latest drag, when it
  // belongs to the correction in progress).
  draw(view, drag) {
    const r = this.renderer;
    this.camera.resize(this.canvas.clientWidth, this.canvas.clientHeight);
    r.begin(this.camera);
    const top = view.scene.boxes[0].centre[2] + view.scene.boxes[0].half_extents[2];
    for (const b of view.scene.boxes) {
      if (b.label === "table") r.box(b.centre, b.half_extents, COLORS.table);
      else if (b.label === "laptop") {
        r.box(b.centre, b.half_extents, COLORS.laptop);
        if (b.radius) r.disc(b.centre[0], b.centre[1], top + 0.001, b.radius, COLORS.laptopZone, true);
      } else r.box(b.centre, b.half_extents, COLORS.object);
    }
    const base = view.scene.base;
    r.cylinder([base[0], base[1], base[2]], [base[3], base[4], base[5]], base[6], COLORS.base, "cup");
    if (view.phase === "goal" && view.goal) r.path(view.goal.tips, 0.007, COLORS.goal, 0.012);
    else r.path(view.plan.tips, 0.008, COLORS.plan, 0.014);
    if (view.corrected) r.path(view.corrected.tips, 0.008, COLORS.corrected, 0.012);
    const arm = view.plan.poses[0];
    r.arm(arm, COLORS.arm, COLORS.joint, false);
    r.cup(arm.tip, arm.cup_axis, COLORS.cup);
    if (drag && drag.cup) {
      r.sphere(drag.cup, 0.03, COLORS.dragged);
      r.cylinder(view.plan.tips[drag.waypoint], drag.cup, 0.003, COLORS.dragged);
    }
    r.end();
  }
}
