// The labbra web player: the exported glTF face (morph targets and their animation, labbra export
// --gltf) drawn by three.js with the engine's own portrait lighting (shaders/face.frag, ported),
// the camera of the engine's renderer (labbra.json), and the audio clock driving the morph
// weights, so the face on the page matches the engine's render of the same frame.
import * as THREE from 'three';
import { GLTFLoader } from './lib/three/examples/jsm/loaders/GLTFLoader.js';

const info = await (await fetch('labbra.json')).json();
const tracks = await (await fetch('tracks.json')).json();

const vertexShader = /* glsl */ `
#include <common>
#include <morphtarget_pars_vertex>
attribute vec4 labbraColor;   // COLOR_0: linear albedo, alpha = specular weight
attribute vec4 _details;      // _DETAILS: hairline distance (mm), eyebrow density, nostril
attribute vec4 _surface;      // _SURFACE: material, pattern coordinates, vermilion / layer (face.h)
varying vec3 vWorld;          // mm, as in the engine's shaders
varying vec3 vNormal;
varying vec4 vColor;
varying vec4 vDetail;
varying vec4 vSurface;
varying vec3 vRest;           // the rest position (mm): where the skin's texture lies (face.frag)
varying vec2 vUv;             // TEXCOORD_0: a base-colour texture's coordinates (TEXTURED)
void main() {
  #include <morphinstance_vertex>
  #include <beginnormal_vertex>
  #include <morphnormal_vertex>
  #include <begin_vertex>
  #include <morphtarget_vertex>
  vec4 world = modelMatrix * vec4(transformed, 1.0);
  vWorld = world.xyz * 1000.0;
  vNormal = normalize(mat3(modelMatrix) * objectNormal);
  vColor = labbraColor;
  vDetail = _details;
  vSurface = _surface;
  vRest = (modelMatrix * vec4(position, 1.0)).xyz * 1000.0;
  vUv = uv;
  gl_Position = projectionMatrix * viewMatrix * world;
}`;

// shaders/face.frag with the engine's constants; the output is encoded to sRGB here, as the
// engine's sRGB render target does.
const fragmentShader = /* glsl */ `
uniform vec3 eyePosition;
uniform vec4 keyLight;
uniform vec4 fillLight;
uniform vec3 background;  // linear
varying vec3 vWorld;
varying vec3 vNormal;
varying vec4 vColor;
varying vec4 vDetail;
varying vec4 vSurface;
varying vec3 vRest;
varying vec2 vUv;
#ifdef TEXTURED
// A glTF material's base-colour texture (face.frag kTextured, kTexturedMask): sRGB, decoded to
// linear by the sampler; wrapped and filtered as the file's sampler says.
uniform sampler2D baseMap;
uniform float alphaCutoff;  // MASKED: below it, no fragment
#endif
const vec3 kKeyColor = vec3(1.05, 0.97, 0.88);
const vec3 kFillColor = vec3(0.30, 0.34, 0.40);
const vec3 kRimColor = vec3(0.35, 0.35, 0.38);
const vec3 kSky = vec3(0.26, 0.28, 0.32);
const vec3 kGround = vec3(0.16, 0.13, 0.12);
const vec3 kHair = vec3(0.036, 0.020, 0.014);
const vec3 kBrow = vec3(0.052, 0.032, 0.022);
const vec3 kNostril = vec3(0.035, 0.012, 0.010);
const vec3 kLipTint = vec3(0.62, 0.33, 0.38);
const vec3 kLash = vec3(0.012, 0.008, 0.006);
const vec3 kIris = vec3(0.117, 0.054, 0.021);
const vec3 kIrisDark = vec3(0.034, 0.017, 0.009);
const vec3 kPupil = vec3(0.0024, 0.0018, 0.0018);
float hash1(float x) { return fract(sin(x * 127.1) * 43758.5453); }
float hash2(vec2 p) { return fract(sin(dot(p, vec2(127.1, 311.7))) * 43758.5453); }
bool eyelashCovers(vec2 pattern, float lengthScale) {
  const float kStrands = 44.0;
  float cell = floor(pattern.x * kStrands);
  float curve = (hash1(cell) - 0.5) * 0.5 * pattern.y;
  float across = abs(fract(pattern.x * kStrands + curve) - 0.5);
  float ends = smoothstep(0.0, 0.25, pattern.x) * smoothstep(1.0, 0.75, pattern.x);
  float len = (0.35 + 0.35 * hash1(cell + 17.0)) * lengthScale * (0.4 + 0.6 * ends);
  float width = 0.14 * (0.4 + 0.6 * lengthScale) * (1.0 - 0.85 * pattern.y / len);
  if (lengthScale >= 0.75 && pattern.y < 0.06 * (0.3 + 0.7 * ends)) return true;  // the lash line
  if (hash1(cell + 41.0) < (lengthScale < 0.75 ? 0.75 : 0.33)) return false;  // the lower row sparser
  return pattern.y < len && across < width;
}
vec2 hairCell(vec2 pattern) {  // face.frag: columns across the azimuth, staggered
  float column = floor(pattern.x * 170.0);
  return vec2(column, floor(pattern.y * 45.0 + hash1(column)));
}
bool hairCovers(vec2 pattern, float height, float hairline, float edgeOn) {  // edgeOn: face.frag
  vec2 cell = hairCell(pattern);
  float reach = hash2(cell);
  float density = smoothstep(-2.0, 7.0, hairline + (hash2(cell + 7.0) - 0.5) * 5.0);
  float column = floor(pattern.x * 170.0);
  float tip = fract(pattern.y * 45.0 + hash1(column));
  float across = abs(fract(pattern.x * 170.0) - 0.5 - (hash2(cell + 3.0) - 0.5) * 0.5);
  return across < 0.3 * (1.0 - 0.6 * tip) && reach * density > height * (0.9 + 1.5 * edgeOn) + 0.06;
}
vec3 corneaNormal(vec3 n, vec2 across) {  // face.frag: the cornea's bulge, for the catchlight
  float r2 = dot(across, across);
  if (r2 > 5.9 * 5.9 || !gl_FrontFacing) return n;
  return normalize(vec3(across, sqrt(7.8 * 7.8 - r2)));
}

vec2 irisSeenThroughCornea(vec2 across, vec3 n, vec3 v) {  // face.frag: refracted to the iris plane
  float r2 = dot(across, across);
  if (r2 >= 5.9 * 5.9 || !gl_FrontFacing) return across;
  vec3 dpdx = dFdx(vWorld), dpdy = dFdy(vWorld);
  vec3 r1 = cross(dpdy, n), r2v = cross(n, dpdx);
  float det = dot(dpdx, r1);
  if (abs(det) < 1e-14) return across;
  vec3 gu = (dFdx(across.x) * r1 + dFdy(across.x) * r2v) / det;
  vec3 gv = (dFdx(across.y) * r1 + dFdy(across.y) * r2v) / det;
  if (dot(gu, gu) < 1e-6 || dot(gv, gv) < 1e-6) return across;
  vec3 eu = normalize(gu), ev = normalize(gv);
  vec3 axis = normalize(n * 12.0 - eu * across.x - ev * across.y);
  eu = normalize(eu - axis * dot(eu, axis));
  ev = normalize(ev - axis * dot(ev, axis));
  float height = sqrt(7.8 * 7.8 - r2);
  float depth = height - sqrt(7.8 * 7.8 - 5.9 * 5.9);
  vec3 t = refract(-v, normalize(axis * height + eu * across.x + ev * across.y), 1.0 / 1.376);
  float run = depth / max(-dot(t, axis), depth / 12.0 + 1e-3);
  return across + run * vec2(dot(t, eu), dot(t, ev));
}

float hairSheen(vec3 n, vec3 h, float height) {  // face.frag: along the strands, combed back
  vec3 comb = normalize(vec3(0.0, -0.35, -1.0));
  vec3 strand = comb - n * dot(comb, n);
  float len = length(strand);
  if (len < 1e-3) return 0.0;
  float across = dot(strand / len, h);
  return 0.07 * pow(sqrt(max(1.0 - across * across, 0.0)), 80.0) * (0.3 + 0.7 * height);
}

float browHairs(vec2 q, float density) {  // face.frag: slanted strands in the brow's coordinates
  if (density <= 0.0) return 0.0;
  float angle = mix(1.15, 0.3, smoothstep(3.0, 14.0, q.x));
  vec2 dir = vec2(cos(angle), sin(angle));
  float along = dot(q, dir), across = dot(q, vec2(-dir.y, dir.x));
  float lane = floor(across / 0.2);
  float shifted = along / 3.0 + hash1(lane);
  float f = fract(shifted);
  float taper = smoothstep(0.0, 0.2, f) * (1.0 - smoothstep(0.65, 1.0, f));
  return step(hash2(vec2(lane, floor(shifted))), min(density * 1.1, 0.95)) * taper;
}

float latticeHash(ivec3 c) {  // face.frag: integer hash of a lattice point
  uint h = (uint(c.x) * 0x8da6b343u) ^ (uint(c.y) * 0xd8163841u) ^ (uint(c.z) * 0xcb1ab31fu);
  h ^= h >> 16; h *= 0x7feb352du; h ^= h >> 15; h *= 0x846ca68bu; h ^= h >> 16;
  return float(h >> 8) * (1.0 / 16777216.0);
}
float valueNoise(vec3 p) {
  vec3 cell = floor(p);
  vec3 f = p - cell;
  f = f * f * (3.0 - 2.0 * f);
  ivec3 c = ivec3(cell);
  float x00 = mix(latticeHash(c), latticeHash(c + ivec3(1, 0, 0)), f.x);
  float x10 = mix(latticeHash(c + ivec3(0, 1, 0)), latticeHash(c + ivec3(1, 1, 0)), f.x);
  float x01 = mix(latticeHash(c + ivec3(0, 0, 1)), latticeHash(c + ivec3(1, 0, 1)), f.x);
  float x11 = mix(latticeHash(c + ivec3(0, 1, 1)), latticeHash(c + ivec3(1, 1, 1)), f.x);
  return mix(mix(x00, x10, f.y), mix(x01, x11, f.y), f.z);
}
// face.frag skinTexture: x tone, y gloss, z height (mm) of the skin's mottle and pores.
vec3 skinTexture(vec3 rest, float amount, float lip) {
  float pixelMm = max(length(dFdx(rest)), length(dFdy(rest)));
  float mottle = valueNoise(rest * (1.0 / 1.7));
  vec3 fineAt = mix(rest * (1.0 / 0.42), vec3(rest.x * (1.0 / 0.32), rest.y * (1.0 / 2.6), rest.z * (1.0 / 0.32)), lip);
  float fine = valueNoise(fineAt + 17.0);
  float fineFade = 1.0 - smoothstep(0.22, 0.45, pixelMm);
  float pore = mix(smoothstep(0.66, 0.9, fine), smoothstep(0.45, 0.8, fine), lip) * fineFade * amount;
  return vec3(1.0 + amount * 0.06 * (mottle - 0.5) - 0.04 * pore,
              (1.0 - 0.55 * pore) * (1.0 + amount * 0.3 * (mottle - 0.5)),
              amount * 0.03 * mottle - 0.02 * pore);
}
vec3 bumped(vec3 n, vec3 position, float height) {  // face.frag: Mikkelsen's screen-space bump
  vec3 dpdx = dFdx(position), dpdy = dFdy(position);
  vec3 r1 = cross(dpdy, n), r2 = cross(n, dpdx);
  float det = dot(dpdx, r1);
  vec3 gradient = sign(det) * (dFdx(height) * r1 + dFdy(height) * r2);
  vec3 bent = abs(det) * n - gradient;
  float len = length(bent);
  return len > 1e-12 ? bent / len : n;
}

float wrapped(vec3 n, vec3 l, float w) { return max((dot(n, l) + w) / (1.0 + w), 0.0); }
vec3 toSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}
void main() {
  vec3 kRimDir = normalize(vec3(0.2, 0.5, -0.9));
  vec3 kKeyDir = normalize(keyLight.xyz);
  vec3 kFillDir = normalize(fillLight.xyz);
  vec3 keyColor = kKeyColor * keyLight.w;
  vec3 fillColor = kFillColor * fillLight.w;
  vec3 n = normalize(vNormal);
  vec3 v = normalize(eyePosition - vWorld);
  if (!gl_FrontFacing) n = -n;
  vec3 albedo = vColor.rgb;
  float spec = vColor.a;
  float shininess = 0.0;  // > 0: a sharp catchlight (the wet cornea)
  int material = int(vSurface.x + 0.5);
  // The skin's texture, worked out for every fragment: screen derivatives need every fragment of
  // a quad to take them (the engine's pipelines are specialised per material instead).
  float lip = smoothstep(-0.5, 0.5, vSurface.w);
  // face.frag: fading towards kMaterialOpaque (0) and kMaterialMouthInside (6) alike
  float skinAmount = vSurface.x <= 5.0 ? clamp(vSurface.x - 4.0, 0.0, 1.0) : clamp(26.0 - 5.0 * vSurface.x, 0.0, 1.0);
  vec3 skin = skinTexture(vRest, skinAmount, lip);
  vec3 skinNormal = bumped(n, vWorld, skin.z);
  float fresnelSheen = 0.0;
  bool details = true;  // the hairline, brows and nostrils painted over (face.frag: not on textures)
#ifdef TEXTURED
  vec4 texel = texture2D(baseMap, vUv);
#ifdef MASKED
  if (texel.a < alphaCutoff) discard;
#endif
  albedo *= texel.rgb;
  details = false;
  // A textured eye (kMaterialEye marked by the import): the cornea's catchlight (face.frag).
  if (material == 3) {
    spec = max(spec, 0.8);
    shininess = 700.0;
  } else {
    material = -1;  // none of the procedural materials
  }
#else
  if (material == 1) {
    if (!eyelashCovers(vSurface.yz, vSurface.w)) discard;
    albedo = kLash * (3.0 - 2.0 * vSurface.w);
    spec = 0.0;
  } else if (material == 3) {
    float r = length(vSurface.yz);
    vec2 seen = irisSeenThroughCornea(vSurface.yz, n, v);
    float rs = length(seen);
    float fibres = 0.85 + 0.3 * hash1(floor(atan(seen.y, seen.x) * 40.0));
    vec3 iris = mix(kIris * fibres, kIrisDark, smoothstep(4.4, 5.8, rs));
    iris = mix(kPupil, iris, smoothstep(1.55, 1.85, rs));
    albedo = mix(iris, albedo, smoothstep(5.75, 5.95, r));
    shininess = 700.0;
    if (!gl_FrontFacing) {  // the inside of the eye, seen through the pupil (face.frag)
      albedo = kPupil;
      spec = 0.0;
    }
  } else if (material == 2) {
    float edgeOn = 1.0 - smoothstep(0.1, 0.7, abs(dot(n, v)));
    if (!hairCovers(vSurface.yz, vSurface.w, vDetail.x, edgeOn)) discard;
    albedo *= 0.7 + 0.6 * hash2(hairCell(vSurface.yz) + 3.0);
  } else {
    albedo = mix(albedo, albedo * kLipTint, lip);
    spec = mix(spec, 0.4, lip);
    albedo *= skin.x;
    spec *= skin.y;
    n = skinNormal;
    fresnelSheen = skinAmount;
  }
#endif
  if (details) {
    float stipple = fract(sin(dot(floor(vWorld.xy * 3.5 + vWorld.z * 2.1), vec2(12.9898, 78.233))) * 43758.5453);
    float hair = 0.8 * smoothstep(0.0, 6.0, vDetail.x + (stipple - 0.5) * 3.0);
    albedo = mix(albedo, kHair * (0.85 + 0.3 * stipple), material == 2 ? 0.0 : hair);
    float brow = material == 2 ? 0.0 : browHairs(vSurface.yz, vDetail.y);
    albedo = mix(albedo, albedo * 0.55 + kBrow * 0.6, material == 2 ? 0.0 : 0.6 * vDetail.y);
    albedo = mix(albedo, kBrow, brow);
    spec *= 1.0 - max(hair, clamp(brow, 0.0, 1.0));
    float nostril = 1.0 - smoothstep(0.55, 1.0, vDetail.z);
    albedo = mix(albedo, kNostril, nostril);
    spec *= 1.0 - nostril;
  }
  vec3 ambient = mix(kGround, kSky, 0.5 + 0.5 * n.y);
  vec3 diffuse = keyColor * wrapped(n, kKeyDir, 0.25) + fillColor * wrapped(n, kFillDir, 0.4)
               + kRimColor * pow(1.0 - max(dot(n, v), 0.0), 3.0) * max(dot(n, kRimDir) + 0.6, 0.0);
  vec3 h = normalize(kKeyDir + v);
  vec3 wet = material == 3 ? corneaNormal(n, vSurface.yz) : n;
  float s = pow(max(dot(wet, h), 0.0), shininess > 0.0 ? shininess : mix(18.0, 90.0, spec)) * spec *
            (shininess > 0.0 ? 1.5 : 0.55);
  vec3 h2 = normalize(kFillDir + v);
  s += pow(max(dot(wet, h2), 0.0), shininess > 0.0 ? shininess : 40.0) * spec * (shininess > 0.0 ? 0.2 : 0.12);
  float fresnel = 0.04 + 0.96 * pow(1.0 - max(dot(n, v), 0.0), 5.0);  // face.frag: skin's Fresnel
  s *= mix(1.0, 0.75 + 6.0 * fresnel, fresnelSheen);
  if (material == 2) s = hairSheen(n, h, vSurface.w);
  vec3 color = albedo * (ambient + diffuse) + vec3(s) * keyColor;
  color = color / (1.0 + 0.18 * color);
  gl_FragColor = vec4(toSrgb(mix(color * 1.12, background, clamp(vDetail.w, 0.0, 1.0))), 1.0);
}`;

THREE.ColorManagement.enabled = false;  // the shader writes sRGB itself; the backdrop is given in sRGB
const canvas = document.getElementById('face');
// Anti-aliasing as the engine does it: supersampled (2x2 at least), not MSAA, which leaves cracks
// along the shared edges of thin triangles in software rasterisers (SwiftShader, lavapipe).
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.max(2, window.devicePixelRatio || 1));
renderer.setSize(info.width, info.height);
renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
const bg = info.background_srgb;
renderer.setClearColor(new THREE.Color(bg[0] / 255, bg[1] / 255, bg[2] / 255), 1);

const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(info.camera.fov_y_deg, info.width / info.height, 0.2, 3.0);
const material = new THREE.ShaderMaterial({
  vertexShader, fragmentShader, side: THREE.DoubleSide,
  uniforms: {
    eyePosition: { value: new THREE.Vector3() },
    keyLight: { value: new THREE.Vector4(...info.lights.key) },
    fillLight: { value: new THREE.Vector4(...info.lights.fill) },
    background: { value: new THREE.Vector3(...info.background_srgb.map(
      (c) => (c / 255 <= 0.04045 ? c / 255 / 12.92 : Math.pow((c / 255 + 0.055) / 1.055, 2.4)))) },
  },
});
// A primitive whose glTF material has a base-colour texture (labbra's export writes one material
// per texture and alpha cutoff): the same lighting, sharing the uniforms above, sampling it; its
// COLOR_0 is the ratio the texture is multiplied by, and the specular weight.
const texturedMaterials = new Map();
function texturedMaterial(map, cutoff) {
  const key = map.uuid + '/' + cutoff;
  if (!texturedMaterials.has(key)) {
    const defines = { TEXTURED: 1 };
    if (cutoff > 0) defines.MASKED = 1;
    texturedMaterials.set(key, new THREE.ShaderMaterial({
      vertexShader, fragmentShader, side: THREE.DoubleSide, defines,
      uniforms: { ...material.uniforms, baseMap: { value: map }, alphaCutoff: { value: cutoff } },
    }));
  }
  return texturedMaterials.get(key);
}

function setView(name) {
  const view = info.camera.views[name];
  camera.position.set(view.eye_mm[0] / 1000, view.eye_mm[1] / 1000, view.eye_mm[2] / 1000);
  camera.up.set(0, 1, 0);
  camera.lookAt(view.target_mm[0] / 1000, view.target_mm[1] / 1000, view.target_mm[2] / 1000);
  material.uniforms.eyePosition.value.set(...view.eye_mm);
  for (const b of ['front', 'profile']) document.getElementById(b).classList.toggle('on', b === name);
}

const gltf = await new GLTFLoader().loadAsync('face.glb');
let mixer = null;
gltf.scene.traverse((o) => {
  if (!o.isMesh) return;
  const g = o.geometry;
  g.setAttribute('labbraColor', g.getAttribute('color'));
  g.deleteAttribute('color');
  if (!g.getAttribute('_surface')) {
    // No _SURFACE in the file: every vertex opaque, no vermilion (face.h kSurfaceDefault).
    const count = g.getAttribute('position').count;
    const surface = new Float32Array(count * 4);
    for (let i = 0; i < count; ++i) surface[4 * i + 3] = -100;
    g.setAttribute('_surface', new THREE.BufferAttribute(surface, 4));
  }
  const map = o.material && o.material.map;
  o.material = map ? texturedMaterial(map, o.material.alphaTest || 0) : material;
  o.frustumCulled = false;  // morphs move the lips beyond the rest pose's bounds
});
scene.add(gltf.scene);
if (gltf.animations.length) {
  mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(gltf.animations[0]).play();
}
setView('front');

const audio = document.getElementById('audio');
audio.preservesPitch = true;  // slow speech keeps its pitch (lip-reading practice)
const scrub = document.getElementById('scrub');
scrub.max = String(info.duration_s);
const caption = document.getElementById('caption');
const plot = document.getElementById('plot');
const ctx = plot.getContext('2d');
const series = [['LH', '#c0392b'], ['LW', '#2471a3'], ['UP', '#229954'], ['LP', '#b9770e']];

function phoneAt(t) {
  for (const p of tracks.phones) if (t >= p.start && t < p.end) return p.ipa || p.phone;
  return '';
}

function drawPlot(t) {
  const w = plot.width, h = plot.height, span = 2.0;  // two seconds around now
  ctx.clearRect(0, 0, w, h);
  let lo = Infinity, hi = -Infinity;
  for (const [k] of series) for (const v of tracks[k]) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (!(hi > lo)) { lo = -1; hi = 1; }
  const y = (v) => h - 14 - (v - lo) / (hi - lo) * (h - 24);
  for (const [k, colour] of series) {
    ctx.strokeStyle = colour; ctx.beginPath();
    tracks[k].forEach((v, i) => {
      const x = ((i / tracks.fps) - t + span / 2) / span * w;
      if (i === 0) ctx.moveTo(x, y(v)); else ctx.lineTo(x, y(v));
    });
    ctx.stroke();
  }
  ctx.strokeStyle = '#555'; ctx.beginPath(); ctx.moveTo(w / 2, 0); ctx.lineTo(w / 2, h); ctx.stroke();
  ctx.font = '11px sans-serif';
  series.forEach(([k, colour], i) => { ctx.fillStyle = colour; ctx.fillText(k, 6 + 28 * i, 11); });
  ctx.fillStyle = '#555'; ctx.fillText(lo.toFixed(1) + '..' + hi.toFixed(1) + ' mm', w - 90, 11);
}

function draw(t) {
  if (mixer) mixer.setTime(Math.min(t, info.duration_s));
  renderer.render(scene, camera);
  scrub.value = String(t);
  document.getElementById('time').textContent = t.toFixed(2) + ' s';
  caption.textContent = document.getElementById('captions').checked ? phoneAt(t) : '';
  drawPlot(t);
}

// The page's clock: the audio's while it plays; where it was left (or sought to) while paused.
let pausedAt = 0;
const now = () => (audio.paused ? pausedAt : audio.currentTime);
function seek(t) {
  pausedAt = Math.max(0, Math.min(t, info.duration_s));
  audio.currentTime = pausedAt;
}
function loop() {
  draw(now());
  if (!audio.paused) requestAnimationFrame(loop);
}
const play = document.getElementById('play');
play.onclick = () => {
  if (!audio.paused) { audio.pause(); return; }
  if (pausedAt >= info.duration_s - 1e-3) seek(0);
  audio.currentTime = pausedAt;
  audio.play();
};
audio.onplay = () => { play.textContent = 'Pause'; requestAnimationFrame(loop); };
audio.onpause = () => { pausedAt = audio.currentTime; play.textContent = 'Play'; draw(now()); };
audio.onended = () => { pausedAt = info.duration_s; play.textContent = 'Play'; draw(now()); };
scrub.oninput = () => { seek(Number(scrub.value)); draw(now()); };
document.getElementById('speed').onchange = (e) => { audio.playbackRate = Number(e.target.value); };
document.getElementById('front').onclick = () => { setView('front'); draw(now()); };
document.getElementById('profile').onclick = () => { setView('profile'); draw(now()); };
document.getElementById('captions').onchange = () => draw(now());
draw(0);

// For tests and embedding pages: show the face at time t (s) in a view, synchronously.
window.labbra = {
  info, tracks,
  show(t, view = 'front') {
    audio.pause();
    seek(t);  // the page's clock follows, so the controls and captions agree
    setView(view);
    draw(now());
    return true;
  },
  ready: true,
};
