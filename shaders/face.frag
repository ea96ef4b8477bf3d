#version 450
#extension GL_GOOGLE_include_directive : require
// engine/web/player.js mirrors this shader for the web player: change both together.
// A simple, pleasant portrait lighting: warm key light from the upper left of the viewer,
// cool fill from the right, a rim light from behind, and a sky/ground ambient. Skin uses
// wrapped diffuse (a cheap stand-in for subsurface scattering); specular is Blinn-Phong
// scaled by the per-vertex specular weight (lips and eyes are wet, hair is not).
layout(location = 0) in vec3 inWorld;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec4 inColor;
layout(location = 3) in vec4 inDetail;
layout(location = 4) in vec4 inSurface;  // material, pattern u, v, vermilion distance / layer (face.h)
layout(location = 5) in vec3 inRest;     // the rest position (mm): where the skin's texture lies
layout(location = 6) in vec2 inUv;       // a base-colour texture's coordinates (glTF)
layout(location = 7) flat in vec2 inTexture;  // x: layer + wrap code / 16, y: alpha cutoff (face.h texcoords)

#include "labbra/face/gpu_shared.h"  // RasterPushConstants, shared with the C++ side

layout(push_constant) uniform Push { RasterPushConstants camera; };
// The key light's shadow map (RasterPass: the opaque surfaces, as deformed, seen from the
// light), sampled only by pipelines made with kShadows.
layout(set = 0, binding = 0) uniform sampler2DShadow shadowMap;
layout(set = 0, binding = 1) uniform ShadowBlock { ShadowUniforms shadow; };
layout(set = 0, binding = 2) uniform sampler2D shadowDepth;  // the same map, its depths as they are
// The face's base-colour textures, one layer each (sRGB: sampled in linear light), repeating.
layout(set = 0, binding = 3) uniform sampler2DArray albedoMap;
// Which material the pipeline draws (the raster pass has one pipeline per material group): on a
// CPU rasteriser both sides of a branch on a varying run, so each variant compiles only its own
// code. The opaque variants have no discard, so their depth test runs before shading; the
// alpha-tested ones draw after them.
const int kSkin = 0;       // kMaterialOpaque and kMaterialOpaqueOneSided: skin, lips, mouth, teeth
const int kEye = 1;        // kMaterialEye
const int kHairShell = 2;  // kMaterialHairShell (alpha-tested)
const int kEyelash = 3;    // kMaterialEyelash (alpha-tested)
const int kTextured = 4;      // a glTF material's base-colour texture, opaque
const int kTexturedMask = 5;  // the same, alpha-tested (glTF alphaMode MASK and BLEND)
layout(constant_id = 0) const int kVariant = kSkin;

layout(location = 0) out vec4 outColor;

const vec3 kKeyColor = vec3(1.05, 0.97, 0.88);
const vec3 kFillColor = vec3(0.30, 0.34, 0.40);
const vec3 kRimDir = normalize(vec3(0.2, 0.5, -0.9));
const vec3 kRimColor = vec3(0.35, 0.35, 0.38);
const vec3 kSky = vec3(0.26, 0.28, 0.32);
const vec3 kGround = vec3(0.16, 0.13, 0.12);
const vec3 kHair = vec3(0.036, 0.020, 0.014);
const vec3 kBrow = vec3(0.052, 0.032, 0.022);
const vec3 kNostril = vec3(0.035, 0.012, 0.010);
// The vermilion as a tint of the skin's albedo (the lip colour over the skin colour), so the
// baked occlusion and mottling carry over.
const vec3 kLipTint = vec3(0.62, 0.33, 0.38);
const vec3 kLash = vec3(0.012, 0.008, 0.006);
const vec3 kIris = vec3(0.117, 0.054, 0.021);
const vec3 kIrisDark = vec3(0.034, 0.017, 0.009);
const vec3 kPupil = vec3(0.0024, 0.0018, 0.0018);

float hash1(float x) { return fract(sin(x * 127.1) * 43758.5453); }
float hash2(vec2 p) { return fract(sin(dot(p, vec2(127.1, 311.7))) * 43758.5453); }

// Eyelash strips (face.h kMaterialEyelash): separate strands along the lid, each tapering from
// root to tip and of its own length; the rest of the strip is not drawn (alpha-tested).
bool eyelashCovers(vec2 pattern, float lengthScale) {
    const float kStrands = 44.0;
    float cell = floor(pattern.x * kStrands);
    float curve = (hash1(cell) - 0.5) * 0.5 * pattern.y;  // strands lean a little
    float across = abs(fract(pattern.x * kStrands + curve) - 0.5);
    // Shorter towards the strip's ends (the lid corners), a third of the strands missing (more
    // three quarters in the lower row, whose short strands read as specks when dense).
    float ends = smoothstep(0.0, 0.25, pattern.x) * smoothstep(1.0, 0.75, pattern.x);
    float length = (0.35 + 0.35 * hash1(cell + 17.0)) * lengthScale * (0.4 + 0.6 * ends);
    // The lower lashes (half as long) are finer, too.
    float width = 0.14 * (0.4 + 0.6 * lengthScale) * (1.0 - 0.85 * pattern.y / length);
    // Along the upper lid the roots stand close: a dark line along the lid margin, as the lash
    // line reads in a photograph (without it the white met bare skin, a doll's eye).
    if (lengthScale >= 0.75 && pattern.y < 0.06 * (0.3 + 0.7 * ends)) return true;
    if (hash1(cell + 41.0) < (lengthScale < 0.75 ? 0.75 : 0.33)) return false;  // the lower row sparser
    return pattern.y < length && across < width;
}

// A strand's cell on the skull, in (azimuth, elevation): columns across the azimuth, four times
// longer in elevation (combed over the scalp), each column staggered so the strand ends do not
// line up.
vec2 hairCell(vec2 pattern) {
    float column = floor(pattern.x * 170.0);
    return vec2(column, floor(pattern.y * 45.0 + hash1(column)));
}

// A shell of hair (kMaterialHairShell): each layer draws the strands that reach its height,
// denser near the scalp. `edgeOn` (0 to 1): how nearly the layer is seen edge-on. There a strand
// crosses the outer layers as a row of separate dots, one per layer, a speckled halo around the
// head; so at the silhouette a layer keeps only the strands that reach well past it.
bool hairCovers(vec2 pattern, float height, float hairline, float edgeOn) {
    vec2 cell = hairCell(pattern);
    float reach = hash2(cell);
    // Past the hairline (a distance interpolated across the triangle) no strand grows; near it
    // they thin out, so the edge is soft and irregular.
    float density = smoothstep(-2.0, 7.0, hairline + (hash2(cell + 7.0) - 0.5) * 5.0);
    // The strand is a line within its column, not the whole cell (blocks up close), tapering to
    // its tip.
    float column = floor(pattern.x * 170.0);
    float tip = fract(pattern.y * 45.0 + hash1(column));
    float across = abs(fract(pattern.x * 170.0) - 0.5 - (hash2(cell + 3.0) - 0.5) * 0.5);
    return across < 0.3 * (1.0 - 0.6 * tip) && reach * density > height * (0.9 + 1.5 * edgeOn) + 0.06;
}

// The wet front of the eye, for its catchlight: over the iris (within 5.9 mm of the optical
// axis) the cornea bulges as a sphere of 7.8 mm radius, so its normal tilts away from the axis by
// the distance across it; beyond, the eye's own surface. The iris drawn behind the cornea is
// flat (and a scan's pupil is a pit); lit by its own normal it had no catchlight. The axis is the
// face's forward (+z): a catchlight stays almost still on a turning eye, as on a real cornea.
vec3 corneaNormal(vec3 n, vec2 across) {
    const float kRadius = 7.8;
    float r2 = dot(across, across);
    if (r2 > 5.9 * 5.9 || !gl_FrontFacing) return n;
    return normalize(vec3(across, sqrt(kRadius * kRadius - r2)));
}

// The iris lies flat at the back of the anterior chamber, behind the clear cornea: seen at an
// angle it slides behind the cornea and foreshortens, and in profile it shows as a narrow disc
// behind a clear bulge, not as a brown cap over the front of the eye. The view ray is refracted
// at the cornea (a sphere of 7.8 mm radius, refractive index 1.376) and followed down to the iris
// plane, which lies the cornea's height over the limbus below the surface (2.7 mm at the axis, as
// in an adult eye's anterior chamber); the iris is drawn where the ray meets it. The pattern's
// coordinates are mm across the optical axis (face.h); their screen-space gradients give the
// eye's own frame as it turns, and the normal of the eyeball (12 mm radius) gives the axis.
vec2 irisSeenThroughCornea(vec2 across, vec3 n, vec3 v) {
    const float kCorneaRadius = 7.8, kLimbus = 5.9, kEyeRadius = 12.0;
    float r2 = dot(across, across);
    if (r2 >= kLimbus * kLimbus || !gl_FrontFacing) return across;
    vec3 dpdx = dFdx(inWorld), dpdy = dFdy(inWorld);
    vec3 r1 = cross(dpdy, n), r2v = cross(n, dpdx);
    float det = dot(dpdx, r1);
    if (abs(det) < 1e-14) return across;
    vec3 gu = (dFdx(across.x) * r1 + dFdy(across.x) * r2v) / det;
    vec3 gv = (dFdx(across.y) * r1 + dFdy(across.y) * r2v) / det;
    if (dot(gu, gu) < 1e-6 || dot(gv, gv) < 1e-6) return across;
    vec3 eu = normalize(gu), ev = normalize(gv);
    vec3 axis = normalize(n * kEyeRadius - eu * across.x - ev * across.y);
    eu = normalize(eu - axis * dot(eu, axis));
    ev = normalize(ev - axis * dot(ev, axis));
    float height = sqrt(kCorneaRadius * kCorneaRadius - r2);
    float depth = height - sqrt(kCorneaRadius * kCorneaRadius - kLimbus * kLimbus);
    vec3 cornea = normalize(axis * height + eu * across.x + ev * across.y);
    vec3 t = refract(-v, cornea, 1.0 / 1.376);
    // How far the ray runs to the iris plane (a grazing ray, at most 12 mm: across the chamber).
    float run = depth / max(-dot(t, axis), depth / 12.0 + 1e-3);
    return across + run * vec2(dot(t, eu), dot(t, ev));
}

// Hair shines along its strands, not like a surface (Kajiya and Kay 1989): a band where the
// half vector is across the strand. A short crop combed back and down: the strand runs along
// the scalp towards the nape. The outer layers, the tips, shine more.
float hairSheen(vec3 n, vec3 h, float height) {
    vec3 comb = normalize(vec3(0.0, -0.35, -1.0));
    vec3 strand = comb - n * dot(comb, n);
    float len = length(strand);
    if (len < 1e-3) return 0.0;
    float across = dot(strand / len, h);
    return 0.07 * pow(sqrt(max(1.0 - across * across, 0.0)), 80.0) * (0.3 + 0.7 * height);
}

// Eyebrow hairs, drawn in the brow's own coordinates (mm along it from the inner end, mm above
// it): slanted strands, upward at the head and lying along the tail, tapering at both ends; some
// lanes left bare so the skin shows between them.
float browHairs(vec2 q, float density) {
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

// A hash of a lattice point (multiply-xorshift rounds on integers): the same bits on every
// device, and cheaper than sin() on a CPU rasteriser.
float latticeHash(ivec3 c) {
    uint h = (uint(c.x) * 0x8da6b343u) ^ (uint(c.y) * 0xd8163841u) ^ (uint(c.z) * 0xcb1ab31fu);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return float(h >> 8) * (1.0 / 16777216.0);
}

// Value noise in [0, 1): the lattice's values blended smoothly in each axis.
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

// The skin's fine texture, below what the vertices can carry (scanned_head.cpp paints the
// centimetre-scale colour): a millimetre mottle, and pores (or, on the vermilion, the lip's
// vertical lines). It lies in the rest pose's coordinates, so it moves with the skin instead of
// swimming over it. A scale finer than about two pixels fades out: it could only alias, and
// shimmer where the skin moves.
// Whether the pipeline draws the skin's fine texture: only where the target's pixels are small
// enough to show it (RasterPass: below kSkinTextureCoarsestMm per pixel, gpu_shared.h). A
// constant, not a branch on a push constant: a CPU rasteriser runs both sides of a branch,
// whatever it decides.
layout(constant_id = 1) const bool kSkinTexture = false;
// Whether the pipeline draws the key light's cast shadows (RenderOptions::shadowStrength > 0):
// 1.65x the time per frame on lavapipe, so a constant, and off unless asked for.
layout(constant_id = 2) const bool kShadows = false;
// Whether the skin variant draws the hair painted on the scalp, the brows and the nostrils
// (RasterPass: off for the triangles where all three are absent, most of the face).
layout(constant_id = 3) const bool kSkinDetails = true;
struct SkinTexture {
    float tone;    // albedo factor
    float gloss;   // specular factor: pores and lines hold less oil
    float height;  // mm, for the bump
};
SkinTexture skinTexture(vec3 rest, float amount, float lip) {
    float pixelMm = max(length(dFdx(rest)), length(dFdy(rest)));
    float mottle = 0.5 + (valueNoise(rest * (1.0 / 1.7)) - 0.5) * (1.0 - smoothstep(0.3, kSkinTextureCoarsestMm, pixelMm));
    // Pores: the sparse peaks of a 0.4 mm noise; lip lines: the same noise stretched along y.
    vec3 fineAt = mix(rest * (1.0 / 0.42), vec3(rest.x * (1.0 / 0.32), rest.y * (1.0 / 2.6), rest.z * (1.0 / 0.32)), lip);
    float fine = valueNoise(fineAt + 17.0);
    float fineFade = 1.0 - smoothstep(0.2, kSkinTextureCoarsestMm, pixelMm);
    float pore = mix(smoothstep(0.66, 0.9, fine), smoothstep(0.45, 0.8, fine), lip) * fineFade * amount;
    SkinTexture t;
    t.tone = 1.0 + amount * 0.06 * (mottle - 0.5) - 0.04 * pore;
    t.gloss = (1.0 - 0.55 * pore) * (1.0 + amount * 0.3 * (mottle - 0.5));
    t.height = amount * 0.03 * mottle - 0.02 * pore;
    return t;
}

// The normal bent by a height field given per fragment (Mikkelsen 2010, "Bump mapping
// unparametrized surfaces on the GPU"): from the screen derivatives of the position and the
// height, so no tangent frame is needed.
vec3 bumped(vec3 n, vec3 position, float height) {
    vec3 dpdx = dFdx(position), dpdy = dFdy(position);
    vec3 r1 = cross(dpdy, n), r2 = cross(n, dpdx);
    float det = dot(dpdx, r1);
    vec3 gradient = sign(det) * (dFdx(height) * r1 + dFdy(height) * r2);
    vec3 bent = abs(det) * n - gradient;
    float len = length(bent);
    return len > 1e-12 ? bent / len : n;
}

// How much of the key light reaches the point. The key is a large source (a studio's soft box),
// so a shadow's edge widens with the distance from the occluder to the surface it falls on
// (percentage-closer soft shadows, Fernando 2005): sharp where a lid meets the eye, soft where the
// nose shades the cheek, softer still where the jaw shades the neck. Five depth taps find the
// occluders' mean depth; eight comparison taps (each the bilinear share of its 2x2 texels), on a
// disc turned per pixel, filter over the penumbra that gives. Looked up a little out along the
// normal, so a lit curved surface does not shadow itself; where the surface turns from the light
// the wrapped diffuse already darkens it, and the map's verdict fades instead of cutting a hard
// terminator.
const vec2 kDisc[8] = vec2[8](vec2(-0.326, -0.406), vec2(-0.840, -0.074), vec2(-0.696, 0.457), vec2(-0.203, 0.621),
                              vec2(0.962, -0.195), vec2(0.473, -0.480), vec2(0.519, 0.767), vec2(0.185, -0.893));
float keyLightReaches(vec3 position, vec3 normal, vec3 toLight) {
    if (!kShadows) return 1.0;
    float texel = shadow.sampling.x, texelMm = shadow.sampling.y;
    float depthMm = shadow.sampling.w;  // the map's depth range in mm
    vec4 clip = shadow.lightViewProjection * vec4(position + normal * (2.0 * texelMm), 1.0);
    vec2 at = clip.xy * 0.5 + 0.5;  // orthographic: w is 1
    // The occluders: the mean depth of the taps nearer the light than the point.
    // (Explicit level 0 throughout: the taps sit in branches that differ between neighbours.)
    float centre = textureLod(shadowDepth, at, 0.0).r;
    float blockers = centre < clip.z ? 1.0 : 0.0, blockerDepth = centre < clip.z ? centre : 0.0;
    for (int i = 0; i < 4; ++i) {
        float d = textureLod(shadowDepth, at + kDisc[2 * i] * (20.0 * texel), 0.0).r;
        if (d < clip.z) {
            blockers += 1.0;
            blockerDepth += d;
        }
    }
    float lit = 1.0;
    if (blockers > 0.0) {
        // The penumbra: a fifth of the distance to the occluders (a source about 11 degrees
        // across), a texel and a half to twenty (as far as the search reached: the jaw shades
        // the neck from 10 cm away, and a penumbra of ten texels drew it as a hard band).
        float distanceMm = (clip.z - blockerDepth / blockers) * depthMm;
        float radius = clamp(0.1 * distanceMm / texelMm, 1.5, 20.0) * texel;
        float turn = 6.2831853 * hash2(floor(gl_FragCoord.xy));
        mat2 rotate = mat2(cos(turn), sin(turn), -sin(turn), cos(turn));
        lit = 0.0;
        for (int i = 0; i < 8; ++i) lit += textureLod(shadowMap, vec3(at + rotate * kDisc[i] * radius, clip.z), 0.0);
        lit *= 0.125;
    }
    float facing = smoothstep(-0.2, 0.2, dot(normal, toLight));
    return mix(1.0, lit, shadow.sampling.z * facing);
}

// One coordinate as a glTF sampler wraps it (glTF 2.0, 3.8.4; the sampler itself repeats):
// 0 repeat, 1 clamp to the edge texels' centres, 2 mirrored repeat.
float wrapCoordinate(float x, int mode, float texels) {
    if (mode == 1) return clamp(x, 0.5 / texels, 1.0 - 0.5 / texels);
    if (mode == 2) {
        float m = mod(x, 2.0);
        return m > 1.0 ? 2.0 - m : m;
    }
    return x;
}

// The base colour at this fragment: the mip level from the unwrapped coordinates, so a clamp or
// a mirror does not show as a seam of the coarsest level.
vec4 baseColorTexel() {
    float layer = floor(inTexture.x);
    int code = int(round(fract(inTexture.x) * 16.0));
    vec2 texels = vec2(textureSize(albedoMap, 0).xy);
    vec2 uv = vec2(wrapCoordinate(inUv.x, code / 3, texels.x), wrapCoordinate(inUv.y, code % 3, texels.y));
    return textureGrad(albedoMap, vec3(uv, layer), dFdx(inUv), dFdy(inUv));
}

float wrapped(vec3 n, vec3 l, float w) { return max((dot(n, l) + w) / (1.0 + w), 0.0); }

void main() {
    vec3 kKeyDir = camera.keyLight.xyz;  // unit vectors (RasterPass::pushConstants)
    vec3 kFillDir = camera.fillLight.xyz;
    vec3 keyColor = kKeyColor * camera.keyLight.w;
    vec3 fillColor = kFillColor * camera.fillLight.w;
    // A textured eye: the import marks a textured eyeball's front kMaterialEye (gltf_import.cpp).
    const bool texturedEye = (kVariant == kTextured || kVariant == kTexturedMask) && abs(inSurface.x - 3.0) < 0.5;
    vec3 n = normalize(inNormal);
    vec3 v = normalize(camera.eyePosition.xyz - inWorld);
    if (!gl_FrontFacing) n = -n;  // inner surfaces of the lips and the cavity
    vec3 albedo = inColor.rgb;
    float spec = inColor.a;
    float fresnelSheen = 0.0;  // skin: how much the specular rises towards grazing (Fresnel)
    if (kVariant == kEyelash) {
        if (!eyelashCovers(inSurface.yz, inSurface.w)) discard;
        albedo = kLash * (3.0 - 2.0 * inSurface.w);  // the lower lashes lighter
        spec = 0.0;
    } else if (kVariant == kEye) {
        // The eye: pupil 3.4 mm, iris 11.7 mm across with radial fibres and a darker limbal
        // ring, then the white.
        // (Where the ray passes the iris's edge, it meets the chamber's dark angle.)
        float r = length(inSurface.yz);
        vec2 seen = irisSeenThroughCornea(inSurface.yz, n, v);
        float rs = length(seen);
        float fibres = 0.85 + 0.3 * hash1(floor(atan(seen.y, seen.x) * 40.0));
        vec3 iris = mix(kIris * fibres, kIrisDark, smoothstep(4.4, 5.8, rs));
        iris = mix(kPupil, iris, smoothstep(1.55, 1.85, rs));
        albedo = mix(iris, albedo, smoothstep(5.75, 5.95, r));
        // The inside of the eye, seen only through the pupil's opening (a scan's iris may be a
        // shell with a hole): dark from every angle, or the far wall shows as a second disc.
        if (!gl_FrontFacing) {
            albedo = kPupil;
            spec = 0.0;
        }
    } else if (kVariant == kHairShell) {
        float edgeOn = 1.0 - smoothstep(0.1, 0.7, abs(dot(n, v)));
        if (!hairCovers(inSurface.yz, inSurface.w, inDetail.x, edgeOn)) discard;
        albedo *= 0.7 + 0.6 * hash2(hairCell(inSurface.yz) + 3.0);  // strand to strand
    } else if (kVariant == kTextured || kVariant == kTexturedMask) {
        vec4 texel = baseColorTexel();
        if (kVariant == kTexturedMask && texel.a < inTexture.y) discard;
        albedo *= texel.rgb;
        // A textured eye (the import marks its front kMaterialEye): the cornea is wet whatever
        // roughness the asset gives its eye mesh.
        if (texturedEye) spec = max(spec, 0.8);
    } else {
        // The vermilion border is a distance interpolated across the triangle: a crisp, smooth
        // edge whatever the vertex spacing.
        float lip = smoothstep(-0.5, 0.5, inSurface.w);
        albedo = mix(albedo, albedo * kLipTint, lip);
        spec = mix(spec, 0.4, lip);
        // The skin's texture (kMaterialSkin 5, faded across a triangle into another material),
        // where the target's pixels are fine enough to show it (kSkinTexture, a specialisation
        // constant: a frame too coarse for it does not pay for it).
        // (From skin, 5, towards the mouth's inside, 6, it fades over the first fifth, as it does
        // towards kMaterialOpaque, 0, over the last fifth.)
        float amount = inSurface.x <= 5.0 ? clamp(inSurface.x - 4.0, 0.0, 1.0) : clamp(26.0 - 5.0 * inSurface.x, 0.0, 1.0);
        if (kSkinTexture) {
            SkinTexture t = skinTexture(inRest, amount, lip);
            albedo *= t.tone;
            spec *= t.gloss;
            n = bumped(n, inWorld, t.height);
        }
        fresnelSheen = amount;
    }
    if ((kVariant == kSkin && kSkinDetails) || kVariant == kHairShell) {
        // Hair: a short crop; the hairline is a distance interpolated across the triangle, so it
        // stays sharp and smooth whatever the vertex spacing. A little stipple breaks its edge.
        // (A hair shell keeps its own colour: its layers darken towards the scalp, the strands
        // shading one another; only its shine goes.)
        float stipple = fract(sin(dot(floor(inWorld.xy * 3.5 + inWorld.z * 2.1), vec2(12.9898, 78.233))) * 43758.5453);
        float hair = 0.8 * smoothstep(0.0, 6.0, inDetail.x + (stipple - 0.5) * 3.0);
        if (kVariant == kSkin) {
            albedo = mix(albedo, kHair * (0.85 + 0.3 * stipple), hair);
            // Under the brow the skin is a little darker; over it, the hairs.
            albedo = mix(albedo, albedo * 0.55 + kBrow * 0.6, 0.6 * inDetail.y);
            float brow = browHairs(inSurface.yz, inDetail.y);
            albedo = mix(albedo, kBrow, brow);
            hair = max(hair, brow);
            // Nostril openings: dark, with a soft rim.
            float nostril = 1.0 - smoothstep(0.55, 1.0, inDetail.z);
            albedo = mix(albedo, kNostril, nostril);
            spec *= 1.0 - nostril;
        }
        spec *= 1.0 - hair;
    }
    float keyReaches = keyLightReaches(inWorld, normalize(gl_FrontFacing ? inNormal : -inNormal), kKeyDir);
    // The mouth's inside takes no cast shadow (face.h kMaterialMouthInside).
    if (kShadows && kVariant == kSkin) keyReaches = mix(keyReaches, 1.0, clamp(inSurface.x - 5.0, 0.0, 1.0));
    // Light scattered under the skin comes out past a shadow's edge, more of it red: the
    // penumbra warms, as on real skin, instead of greying.
    vec3 keyShade = kVariant == kSkin || kVariant == kTextured ? vec3(pow(keyReaches, 0.75), keyReaches, keyReaches)
                                                                : vec3(keyReaches);
    vec3 ambient = mix(kGround, kSky, 0.5 + 0.5 * n.y);
    float rim = 1.0 - max(dot(n, v), 0.0);
    vec3 diffuse = keyColor * keyShade * wrapped(n, kKeyDir, 0.25) + fillColor * wrapped(n, kFillDir, 0.4)
                 + kRimColor * (rim * rim * rim) * max(dot(n, kRimDir) + 0.6, 0.0);
    float s = 0.0;
    if (kVariant != kEyelash) {
        // Blinn-Phong: the wet cornea a sharp catchlight, the rest by its specular weight.
        vec3 h = normalize(kKeyDir + v);
        vec3 h2 = normalize(kFillDir + v);
        if (kVariant == kEye || texturedEye) {
            vec3 wet = corneaNormal(n, inSurface.yz);
            s = pow(max(dot(wet, h), 0.0), 700.0) * spec * 1.5 + pow(max(dot(wet, h2), 0.0), 700.0) * spec * 0.2;
        } else if (kVariant == kHairShell) {
            s = hairSheen(n, h, inSurface.w);
        } else {
            s = pow(max(dot(n, h), 0.0), mix(18.0, 90.0, spec)) * spec * 0.55 +
                pow(max(dot(n, h2), 0.0), 40.0) * spec * 0.12;
            // Skin reflects more towards grazing (Schlick's Fresnel, from a reflectance of 4 %):
            // the sheen along the cheek's and the nose's edges.
            float fresnel = 0.04 + 0.96 * pow(1.0 - max(dot(n, v), 0.0), 5.0);
            s *= mix(1.0, 0.75 + 6.0 * fresnel, fresnelSheen);
        }
    }
    vec3 color = albedo * (ambient + diffuse) + vec3(s * keyReaches) * keyColor;
    // Gentle filmic shoulder so highlights do not clip harshly.
    color = color / (1.0 + 0.18 * color);
    // A bust fades into the background towards its cut (inDetail.w), as in a studio portrait.
    outColor = vec4(mix(color * 1.12, camera.background.rgb, clamp(inDetail.w, 0.0, 1.0)), 1.0);
}
