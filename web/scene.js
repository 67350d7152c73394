// The 3D scene: the selected vehicle to scale (shell, arms, rotors with their thrust, the two
// plates on their rails, the shell centre and the COM), the rest of the fleet as instances,
// the trail, the target, home, the mission and the geofence on a ground grid.
//
// svquad works in NED with the body in FRD; three.js is y-up. A NED vector (n, e, d) is drawn
// at (e, -d, -n), and the body is modelled in FRD mapped the same way, so the attitude
// quaternion (w, x, y, z) of FRD→NED becomes (w, y, -z, -x) here.
import * as THREE from './vendor/three/three.module.js';
import { OrbitControls } from './vendor/three/OrbitControls.js';

export function ned(n, e, d) {
  return new THREE.Vector3(e, -d, -n);
}

function quat(q) {
  return new THREE.Quaternion(q[2], -q[3], -q[1], q[0]);
}

const TRAIL_POINTS = 4000;
// Where the camera starts, from the vehicle: behind, right and above it, in three.js axes.
const CAMERA_OFFSET = new THREE.Vector3(1.6, 1.4, 2.2);
// Thrust bars: this many metres per newton.
const THRUST_M_PER_N = 0.04;

// The ground: lines every metre to 60 m around the camera's target and every 10 m to 600 m,
// fading into the background towards their edges, moved with the target. Each line is made
// of short segments: SwiftShader, the browser's software WebGL, drops a whole line that
// passes behind the camera (GridHelper's 200 m lines vanished near the ground), and a plane
// shaded or textured as a grid costs it more than the lines.
function groundGrid(half, spacing, segment, color, background) {
  const positions = [];
  const colors = [];
  const c = new THREE.Color();
  const fade = (x, z) => c.copy(color).lerp(background, Math.min(1, Math.hypot(x, z) / half));
  const push = (x0, z0, x1, z1) => {
    positions.push(x0, 0, z0, x1, 0, z1);
    fade(x0, z0).toArray(colors, colors.length);
    fade(x1, z1).toArray(colors, colors.length);
  };
  for (let a = -half; a <= half; a += spacing) {
    for (let b = -half; b < half; b += segment) {
      if (Math.hypot(a, b) > half && Math.hypot(a, b + segment) > half) continue;
      push(a, b, a, b + segment);
      push(b, a, b + segment, a);
    }
  }
  const geom = new THREE.BufferGeometry();
  geom.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  geom.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
  const lines = new THREE.LineSegments(geom, new THREE.LineBasicMaterial({ vertexColors: true }));
  lines.frustumCulled = false;
  // Moved by whole segments, its lines stay put on the ground.
  lines.userData.snap = segment;
  return lines;
}

export class Scene {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: false });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1b1f24);
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.02, 5000);
    this.camera.position.copy(CAMERA_OFFSET);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0, 0, 0);
    this.follow = true;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(5, 10, 3);
    this.scene.add(sun);
    this.grids = [
      groundGrid(60, 1, 2, new THREE.Color(0x3a424c), this.scene.background),
      groundGrid(600, 10, 20, new THREE.Color(0x5d6979), this.scene.background),
    ];
    this.grids.forEach((g) => this.scene.add(g));
    this.ground = new THREE.Plane(new THREE.Vector3(0, 1, 0), 0);
    this.overlays = new THREE.Group();
    this.scene.add(this.overlays);
    this.vehicle = null;
    this.fleet = null;
    this.fleetSize = 0;
    this.trail = this.makeTrail();
    this.target = new THREE.Mesh(new THREE.TorusGeometry(0.15, 0.015, 8, 32),
      new THREE.MeshBasicMaterial({ color: 0xffcc33 }));
    this.target.rotation.x = Math.PI / 2;
    this.target.visible = false;
    this.scene.add(this.target);
    // Flat on the ground, so that it never hides a vehicle standing on it.
    this.home = new THREE.Mesh(new THREE.RingGeometry(0.3, 0.4, 4, 1, Math.PI / 4),
      new THREE.MeshBasicMaterial({ color: 0x33aaff, side: THREE.DoubleSide }));
    this.home.rotation.x = -Math.PI / 2;
    this.scene.add(this.home);
    this.lastOverlayKey = '';
    this.lastFocus = null;
    this.setAirframe({ arm_length_m: 0.225, plate_travel_m: 0.15 });
    window.addEventListener('resize', () => this.resize());
    this.resize();
  }

  resize() {
    const w = this.container.clientWidth || window.innerWidth;
    const h = this.container.clientHeight || window.innerHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  makeTrail() {
    const geom = new THREE.BufferGeometry();
    geom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(TRAIL_POINTS * 3), 3));
    geom.setDrawRange(0, 0);
    const line = new THREE.Line(geom, new THREE.LineBasicMaterial({ color: 0x66ddff }));
    line.frustumCulled = false;
    this.scene.add(line);
    return { line, n: 0 };
  }

  clearTrail() {
    this.trail.n = 0;
    this.trail.line.geometry.setDrawRange(0, 0);
  }

  pushTrail(p) {
    const t = this.trail;
    const attr = t.line.geometry.attributes.position;
    if (t.n > 0) {
      const i = (t.n - 1) * 3;
      const dx = attr.array[i] - p.x, dy = attr.array[i + 1] - p.y, dz = attr.array[i + 2] - p.z;
      if (dx * dx + dy * dy + dz * dz < 0.0025) return;
    }
    if (t.n === TRAIL_POINTS) {
      attr.array.copyWithin(0, 3);
      t.n -= 1;
    }
    attr.array.set([p.x, p.y, p.z], t.n * 3);
    t.n += 1;
    attr.needsUpdate = true;
    t.line.geometry.setDrawRange(0, t.n);
  }

  // The vehicle in FRD, each part placed at M·p_frd (forward = -z, right = +x, down = -y).
  setAirframe(af) {
    if (this.vehicle) this.scene.remove(this.vehicle.root);
    const l = af.arm_length_m;
    const travel = af.plate_travel_m;
    const root = new THREE.Group();
    const frd = (x, y, z) => new THREE.Vector3(y, -z, -x);
    const mat = (c) => new THREE.MeshStandardMaterial({ color: c, metalness: 0.2, roughness: 0.6 });
    const shell = new THREE.Mesh(new THREE.BoxGeometry(0.12, 0.05, 0.12), mat(0x8892a0));
    root.add(shell);
    const rotors = [];
    const bars = [];
    const arms = [[1, 0], [0, 1], [-1, 0], [0, -1]];
    arms.forEach(([fx, fy], i) => {
      const arm = new THREE.Mesh(new THREE.BoxGeometry(fy ? 0.02 : 0.02, 0.015, 0.02), mat(0x555c66));
      arm.scale.set(fy ? l / 0.02 : 1, 1, fx ? l / 0.02 : 1);
      arm.position.copy(frd(fx * l / 2, fy * l / 2, 0));
      root.add(arm);
      const rotor = new THREE.Mesh(new THREE.CylinderGeometry(0.09, 0.09, 0.006, 24),
        new THREE.MeshStandardMaterial({ color: i === 0 ? 0xff6644 : 0xccd3dd, transparent: true, opacity: 0.7 }));
      rotor.position.copy(frd(fx * l, fy * l, -0.03));
      root.add(rotor);
      rotors.push(rotor);
      const bar = new THREE.Mesh(new THREE.CylinderGeometry(0.008, 0.008, 1, 8),
        new THREE.MeshBasicMaterial({ color: 0xffaa33 }));
      bar.position.copy(frd(fx * l, fy * l, -0.03));
      root.add(bar);
      bars.push(bar);
    });
    // Rails along each plate's travel, and the plates on them, below the shell.
    const rail = (from, to, color) => {
      const g = new THREE.BufferGeometry().setFromPoints([from, to]);
      root.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color })));
    };
    rail(frd(0, -travel, 0.04), frd(0, travel, 0.04), 0x88cc88);
    rail(frd(-travel, 0, 0.05), frd(travel, 0, 0.05), 0x88aacc);
    const ep1 = new THREE.Mesh(new THREE.BoxGeometry(0.05, 0.01, 0.09), mat(0x44cc66));
    const ep2 = new THREE.Mesh(new THREE.BoxGeometry(0.09, 0.01, 0.05), mat(0x4488ee));
    root.add(ep1, ep2);
    const centre = new THREE.Mesh(new THREE.SphereGeometry(0.012, 12, 8),
      new THREE.MeshBasicMaterial({ color: 0xffffff, depthTest: false }));
    const com = new THREE.Mesh(new THREE.SphereGeometry(0.016, 12, 8),
      new THREE.MeshBasicMaterial({ color: 0xff3355, depthTest: false }));
    centre.renderOrder = com.renderOrder = 2;
    root.add(centre, com);
    this.scene.add(root);
    this.vehicle = { root, rotors, bars, ep1, ep2, com, frd, l };
  }

  ensureFleet(n) {
    if (this.fleetSize === n) return;
    if (this.fleet) this.scene.remove(this.fleet);
    this.fleetSize = n;
    this.fleet = null;
    if (n <= 1) return;
    const geom = new THREE.BoxGeometry(0.45, 0.05, 0.45);
    // Lambert, not the PBR material: cheaper per pixel where vehicles crowd together (with
    // --spacing 0 a fleet starts box over box).
    this.fleet = new THREE.InstancedMesh(geom, new THREE.MeshLambertMaterial({ color: 0x99a4b0 }), n);
    this.fleet.frustumCulled = false;
    this.scene.add(this.fleet);
  }

  // Draws the fleet's poses; the selected one in detail with `detail`'s extras.
  update(poses, selected, detail) {
    this.ensureFleet(poses.length);
    const m = new THREE.Matrix4();
    const hide = new THREE.Matrix4().makeScale(0, 0, 0);
    if (this.fleet) {
      poses.forEach((p, i) => {
        if (i === selected) {
          this.fleet.setMatrixAt(i, hide);
        } else {
          m.compose(ned(p.ned[0], p.ned[1], p.ned[2]), quat(p.q), new THREE.Vector3(1, 1, 1));
          this.fleet.setMatrixAt(i, m);
        }
      });
      this.fleet.instanceMatrix.needsUpdate = true;
    }
    const p = poses[selected];
    if (!p) return;
    const v = this.vehicle;
    const pos = ned(p.ned[0], p.ned[1], p.ned[2]);
    v.root.position.copy(pos);
    v.root.quaternion.copy(quat(p.q));
    v.ep1.position.copy(v.frd(0, p.plates[0], 0.04));
    v.ep2.position.copy(v.frd(p.plates[1], 0, 0.05));
    p.thrust.forEach((t, i) => {
      const len = Math.max(t * THRUST_M_PER_N, 0.001);
      v.bars[i].scale.set(1, len, 1);
      const base = v.rotors[i].position;
      v.bars[i].position.set(base.x, base.y + len / 2, base.z);
    });
    if (detail) {
      v.com.position.copy(v.frd(detail.com_xy[0], detail.com_xy[1], 0));
      this.drawTarget(detail.target_ned);
      this.home.position.copy(ned(detail.home_ned[0], detail.home_ned[1], detail.home_ned[2] - 0.005));
      this.drawOverlays(detail);
    }
    this.pushTrail(pos);
    this.focus(pos);
  }

  // Replays have the trace only: the pose, plates, thrusts and COM.
  updateFromTrace(s) {
    const c = Math.cos, sn = Math.sin;
    const [r, pi, y] = [s.roll / 2, s.pitch / 2, s.yaw / 2];
    // ZYX Euler angles to the FRD→NED quaternion.
    const q = [
      c(r) * c(pi) * c(y) + sn(r) * sn(pi) * sn(y),
      sn(r) * c(pi) * c(y) - c(r) * sn(pi) * sn(y),
      c(r) * sn(pi) * c(y) + sn(r) * c(pi) * sn(y),
      c(r) * c(pi) * sn(y) - sn(r) * sn(pi) * c(y),
    ];
    const pose = { ned: [s.n, s.e, s.d], q, plates: [s.ep1, s.ep2], thrust: s.thrust };
    this.update([pose], 0, null);
    this.vehicle.com.position.copy(this.vehicle.frd(s.com_x, s.com_y, 0));
    this.drawTarget(Number.isFinite(s.n_sp) ? [s.n_sp, s.e_sp, Number.isFinite(s.alt_sp) ? -s.alt_sp : s.d] : null);
  }

  drawTarget(t) {
    this.target.visible = !!t;
    if (t) this.target.position.copy(ned(t[0], t[1], t[2]));
  }

  drawOverlays(d) {
    const key = JSON.stringify([d.mission, d.fence, d.index]);
    if (key === this.lastOverlayKey) return;
    this.lastOverlayKey = key;
    this.overlays.clear();
    if (d.mission.length) {
      const pts = d.mission.map((p) => ned(p[0], p[1], p[2]));
      this.overlays.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts),
        new THREE.LineBasicMaterial({ color: 0xffdd55 })));
      pts.forEach((p) => {
        const dot = new THREE.Mesh(new THREE.SphereGeometry(0.15, 12, 8),
          new THREE.MeshBasicMaterial({ color: 0xffdd55 }));
        dot.position.copy(p);
        this.overlays.add(dot);
      });
    }
    d.fence.forEach((z) => {
      const pts = z.ne.map(([n, e]) => ned(n, e, -0.02));
      this.overlays.add(new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(pts),
        new THREE.LineBasicMaterial({ color: z.inclusion ? 0x55ee77 : 0xff5555 })));
    });
  }

  // Keeps the camera's offset from the vehicle while following it.
  focus(pos) {
    if (this.follow && this.lastFocus) {
      const delta = pos.clone().sub(this.lastFocus);
      this.camera.position.add(delta);
      this.controls.target.add(delta);
    } else if (this.follow) {
      // The first pose: the camera behind and above it, wherever it is (a page opened on a
      // vehicle in the air would otherwise look at it from below).
      this.controls.target.copy(pos);
      this.camera.position.copy(pos).add(CAMERA_OFFSET);
    }
    this.lastFocus = pos.clone();
  }

  // The ground point (north, east) under a click, or null.
  groundAt(clientX, clientY) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1,
      -((clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = new THREE.Vector3();
    if (!ray.ray.intersectPlane(this.ground, hit)) return null;
    return { n: -hit.z, e: hit.x };
  }

  render() {
    this.controls.update();
    const t = this.controls.target;
    this.grids.forEach((g) => {
      const snap = g.userData.snap;
      g.position.x = Math.round(t.x / snap) * snap;
      g.position.z = Math.round(t.z / snap) * snap;
    });
    this.renderer.render(this.scene, this.camera);
  }
}
