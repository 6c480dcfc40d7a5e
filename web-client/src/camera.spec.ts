import { describe, expect, it } from "vitest";
import {
  cameraEye,
  cameraForward,
  cameraRight,
  cameraUp,
  defaultCamera,
  dragToOrbitAngles,
  orbit,
  pan,
  quatFromBasis,
  rotate,
  standardCamera,
  viewHeightAtTarget,
  wheelToZoomFactor,
  zoom,
  type Vec3,
} from "./camera";

function expectVec(actual: Vec3, expected: Vec3, digits = 9): void {
  expect(actual.x).toBeCloseTo(expected.x, digits);
  expect(actual.y).toBeCloseTo(expected.y, digits);
  expect(actual.z).toBeCloseTo(expected.z, digits);
}

describe("camera basics", () => {
  it("default camera looks down -z from +z", () => {
    const c = defaultCamera();
    expectVec(cameraForward(c), { x: 0, y: 0, z: -1 });
    expectVec(cameraEye(c), { x: 0, y: 0, z: 100 });
  });

  it("orbit keeps the distance to the target and yaws toward +x for a rightward drag", () => {
    const c = defaultCamera();
    const { yaw, pitch } = dragToOrbitAngles(100, 0, 200);
    expect(yaw).toBeCloseTo(Math.PI / 2);
    expect(pitch).toBe(0);
    const turned = orbit(c, yaw, pitch);
    expectVec(cameraForward(turned), { x: 1, y: 0, z: 0 });
    const eye = cameraEye(turned);
    expect(Math.hypot(eye.x, eye.y, eye.z)).toBeCloseTo(100);
    // The input camera is left untouched.
    expectVec(cameraForward(c), { x: 0, y: 0, z: -1 });
  });

  it("orbit keeps the orientation a unit quaternion over many steps", () => {
    let c = defaultCamera();
    for (let i = 0; i < 1000; ++i) c = orbit(c, 0.013, -0.007);
    const q = c.orientation;
    expect(Math.hypot(q.w, q.x, q.y, q.z)).toBeCloseTo(1, 12);
  });

  it("pan moves the target opposite to the camera right by the view height fraction", () => {
    const c = defaultCamera();
    const moved = pan(c, 0.5, 0.25);
    expectVec(moved.target, { x: -50, y: 25, z: 0 });
  });

  it("zoom shrinks the orthographic height, or the perspective distance, and clamps silly factors", () => {
    const c = defaultCamera();
    expect(zoom(c, 2).orthoHeightUm).toBeCloseTo(50);
    expect(zoom({ ...c, projection: "perspective" }, 4).distance).toBeCloseTo(25);
    expect(zoom(c, Number.NaN).orthoHeightUm).toBeCloseTo(100);
    expect(zoom(c, 1e9).orthoHeightUm).toBeCloseTo(0.1);
  });

  it("wheel down zooms out, wheel up zooms in", () => {
    expect(wheelToZoomFactor(100)).toBeLessThan(1);
    expect(wheelToZoomFactor(-100)).toBeGreaterThan(1);
    expect(wheelToZoomFactor(0)).toBe(1);
  });

  it("perspective view height follows distance and field of view", () => {
    const c = { ...defaultCamera(), projection: "perspective" as const, distance: 10, fovYDeg: 90 };
    expect(viewHeightAtTarget(c)).toBeCloseTo(20);
  });
});

describe("standard views (twin of core::standard_camera)", () => {
  const extent = { x: 102.4, y: 102.4, z: 76.8 };

  it("top looks down +z with image up along -y", () => {
    const c = standardCamera("top", extent, 1, "orthographic");
    expectVec(cameraForward(c), { x: 0, y: 0, z: 1 });
    expectVec(cameraUp(c), { x: 0, y: -1, z: 0 });
    expectVec(cameraRight(c), { x: 1, y: 0, z: 0 });
    expect(c.orthoHeightUm).toBeCloseTo(102.4 * 1.1);
  });

  it("every standard view has a right-handed orthonormal basis", () => {
    for (const view of ["top", "bottom", "front", "back", "left", "right"] as const) {
      const c = standardCamera(view, extent, 16 / 9, "perspective");
      const r = cameraRight(c);
      const u = cameraUp(c);
      const f = cameraForward(c);
      // right x up = back = -forward
      expectVec({ x: r.y * u.z - r.z * u.y, y: r.z * u.x - r.x * u.z, z: r.x * u.y - r.y * u.x }, {
        x: -f.x,
        y: -f.y,
        z: -f.z,
      });
      expect(c.distance).toBeGreaterThan(0);
    }
  });

  it("wide viewports frame by width", () => {
    const c = standardCamera("front", { x: 200, y: 10, z: 20 }, 2, "orthographic", 30, 1);
    expect(c.orthoHeightUm).toBeCloseTo(100);
  });

  it("quatFromBasis inverts rotate for all branches of the conversion", () => {
    const bases: [Vec3, Vec3, Vec3][] = [
      [{ x: 1, y: 0, z: 0 }, { x: 0, y: 1, z: 0 }, { x: 0, y: 0, z: 1 }],
      [{ x: 1, y: 0, z: 0 }, { x: 0, y: -1, z: 0 }, { x: 0, y: 0, z: -1 }],
      [{ x: -1, y: 0, z: 0 }, { x: 0, y: 1, z: 0 }, { x: 0, y: 0, z: -1 }],
      [{ x: -1, y: 0, z: 0 }, { x: 0, y: -1, z: 0 }, { x: 0, y: 0, z: 1 }],
    ];
    for (const [r, u, b] of bases) {
      const q = quatFromBasis(r, u, b);
      expectVec(rotate(q, { x: 1, y: 0, z: 0 }), r);
      expectVec(rotate(q, { x: 0, y: 1, z: 0 }), u);
      expectVec(rotate(q, { x: 0, y: 0, z: 1 }), b);
    }
  });
});
