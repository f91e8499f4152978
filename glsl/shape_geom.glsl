#ifndef VKPARALLAX_SHAPE_GEOM
#define VKPARALLAX_SHAPE_GEOM
#include "params.glsl"
#include "constants.glsl"
// The closed shapes of spec §6, analytic: ray-shape intersection (the base shape and its
// inset share one parametrised function: the inset by depth a of each shape is the same
// kind of shape, a smaller sphere, cube or cylinder, a thinner torus), the inverse mapping
// (point -> region, uv, depth below the base surface) and each region's tangent frame
// (T = +u, B = +v = T x N, N outward) with the world length of one uv unit along T and B
// (the local footprint: mip selection and the never-skipping steps). SHAPE is the shape
// kernel's specialization constant.
layout(constant_id = SPEC_SHAPE) const int SHAPE = SHAPE_SPHERE;

const float TORUS_TUBE = 0.4;

// R: the world length of one texture repeat along u on the reference line (spec §6).
float repeat_length() {
    float t = P.tiling;
    if (SHAPE == SHAPE_SPHERE) return PI / t;
    if (SHAPE == SHAPE_CUBE) return 2.0 / t;
    if (SHAPE == SHAPE_CYLINDER) return 2.0 * PI / (3.0 * t);
    return TORUS_TUBE * PI / t;
}

float bounding_radius() {
    if (SHAPE == SHAPE_SPHERE) return 1.0;
    if (SHAPE == SHAPE_CUBE) return 1.7320508;
    if (SHAPE == SHAPE_CYLINDER) return 1.4142136;
    return 1.0 + TORUS_TUBE;
}

// The torus' signed distance for the tube radius 0.4 - a (exact: the tube is round).
float torus_sdf(vec3 p, float a) {
    return length(vec2(length(p.xz) - 1.0, p.y)) - (TORUS_TUBE - a);
}

// Where the ray ro + t rd (rd unit) first enters the shape inset by a, at t >= t_min, and
// where it leaves it again: false if it does not. A start inside gives t_in = t_min.
// The torus is sphere-traced on its exact distance with a step floor SDF_FLOOR (a ray that
// grazes the tube would otherwise crawl: each step shrinks the distance by only about
// 1 - sin(angle)); a step that lands on the other side is bisected back to the surface. A
// chord shorter than the floor can be stepped over: it lies under 2e-6 deep.
const int SDF_ITERS = 256;
const float SDF_EPS = 2e-6;
const float SDF_FLOOR = 2e-3;

bool bounded(vec3 ro, vec3 rd, float r, float t_min, out float t0, out float t1) {
    float b = dot(ro, rd), c = dot(ro, ro) - r * r, disc = b * b - c;
    if (disc < 0.0) return false;
    float s = sqrt(disc);
    t0 = max(-b - s, t_min);
    t1 = -b + s;
    return t1 >= t0;
}

// The crossing of the torus surface between lo (on the `outside` side) and hi (not).
float torus_bisect(vec3 ro, vec3 rd, float a, float lo, float hi, float side) {
    for (int i = 0; i < 24; ++i) {
        float mid = 0.5 * (lo + hi);
        if (side * torus_sdf(ro + mid * rd, a) > 0.0) lo = mid; else hi = mid;
    }
    return hi;
}

// (the bisection runs once, after the loop: lavapipe runs a loop's whole body for every
// lane, so a bisection inside it would cost every step)
bool torus_enter(vec3 ro, vec3 rd, float a, float t_min, float t_max, out float t) {
    t = t_min;
    float prev = t_min, d = 1.0;
    bool found = false;
    for (int i = 0; i < SDF_ITERS; ++i) {
        d = torus_sdf(ro + t * rd, a);
        if (d < SDF_EPS) { found = true; break; }
        prev = t;
        t += max(d, SDF_FLOOR);
        if (t > t_max) break;
    }
    if (!found) return false;
    if (d < 0.0 && t > t_min) t = torus_bisect(ro, rd, a, prev, t, 1.0);
    return true;
}

// (it starts a floor step in: at t_in itself, on the surface, the distance is 0)
float torus_leave(vec3 ro, vec3 rd, float a, float t_in, float t_max) {
    float t = t_in + SDF_FLOOR, prev = t_in, d = 1.0;
    for (int i = 0; i < SDF_ITERS; ++i) {
        d = -torus_sdf(ro + t * rd, a);
        if (d < SDF_EPS) break;
        prev = t;
        t += max(d, SDF_FLOOR);
        if (t > t_max) return t_max;
    }
    if (d < 0.0) t = torus_bisect(ro, rd, a, prev, t, -1.0);
    return min(t, t_max);
}

bool shape_interval(vec3 ro, vec3 rd, float a, float t_min, out float t0, out float t1) {
    t0 = 0.0; t1 = -1.0;
    float s = 1.0 - a;
    if (SHAPE == SHAPE_SPHERE) return bounded(ro, rd, s, t_min, t0, t1);
    if (SHAPE == SHAPE_CUBE || SHAPE == SHAPE_CYLINDER) {
        // slabs: y for both, x and z for the cube, the infinite cylinder for the cylinder
        vec3 inv = 1.0 / mix(rd, vec3(1e-30), lessThan(abs(rd), vec3(1e-30)));
        vec3 lo = (-s - ro) * inv, hi = (s - ro) * inv;
        vec3 n3 = min(lo, hi), f3 = max(lo, hi);
        float tn = n3.y, tf = f3.y;
        if (SHAPE == SHAPE_CUBE) {
            tn = max(tn, max(n3.x, n3.z));
            tf = min(tf, min(f3.x, f3.z));
        } else {
            vec2 o = ro.xz, d = rd.xz;
            float qa = dot(d, d), qb = dot(o, d), qc = dot(o, o) - s * s;
            if (qa < 1e-20) {
                if (qc > 0.0) return false;
            } else {
                float disc = qb * qb - qa * qc;
                if (disc < 0.0) return false;
                float r = sqrt(disc);
                tn = max(tn, (-qb - r) / qa);
                tf = min(tf, (-qb + r) / qa);
            }
        }
        t0 = max(tn, t_min);
        t1 = tf;
        return t1 >= t0;
    }
    // torus: within its bounding sphere, enter and leave by sphere tracing
    float b0, b1;
    if (!bounded(ro, rd, 1.0 + TORUS_TUBE - a + 1e-4, t_min, b0, b1)) return false;
    if (!torus_enter(ro, rd, a, b0, b1, t0)) return false;
    t1 = torus_leave(ro, rd, a, t0, b1);
    return true;
}

// Where the ray first enters the shape inset by a within [t_min, t_max] (false: it does not):
// the torus traces only the entry (from inside the shell).
bool shape_enter(vec3 ro, vec3 rd, float a, float t_min, float t_max, out float t) {
    if (SHAPE != SHAPE_TORUS) {
        float t1;
        return shape_interval(ro, rd, a, t_min, t, t1) && t <= t_max;
    }
    float b0, b1;
    if (!bounded(ro, rd, 1.0 + TORUS_TUBE - a + 1e-4, t_min, b0, b1)) return false;
    return torus_enter(ro, rd, a, b0, min(b1, t_max), t);
}

// The inverse mapping: region, uv and depth of a point near the surface (spec §6). Regions:
// cube 0 +y, 1 -y, 2 +z, 3 -z, 4 +x, 5 -x (the tie order); cylinder 0 side, 1 top, 2 bottom;
// sphere and torus 0.
int shape_region(vec3 p) {
    if (SHAPE == SHAPE_CUBE) {
        vec3 a = abs(p);
        if (a.y >= a.x && a.y >= a.z) return p.y >= 0.0 ? 0 : 1;
        if (a.x >= a.z) return p.x >= 0.0 ? 4 : 5;
        return p.z >= 0.0 ? 2 : 3;
    }
    if (SHAPE == SHAPE_CYLINDER) {
        float side = 1.0 - length(p.xz);
        if (side <= 1.0 - abs(p.y)) return 0;
        return p.y >= 0.0 ? 1 : 2;
    }
    return 0;
}

float shape_depth(vec3 p) {
    if (SHAPE == SHAPE_SPHERE) return 1.0 - length(p);
    if (SHAPE == SHAPE_CUBE) return 1.0 - max(abs(p.x), max(abs(p.y), abs(p.z)));
    if (SHAPE == SHAPE_CYLINDER) return min(1.0 - length(p.xz), 1.0 - abs(p.y));
    return -torus_sdf(p, 0.0);
}

// atan(y, x) with one division: Mesa lowers the built-in to a reciprocal and a second
// division, and on llvmpipe each is a real one, a long step in the chain of every march
// sample (docs/performance.md §6). The same odd polynomial of degree 11 for atan on
// [0, 1] (within 3.3e-6 rad), then the octant and the quadrant.
float atan2_1div(float y, float x) {
    float ax = abs(x), ay = abs(y);
    float a = min(ax, ay) / max(max(ax, ay), 1e-30);
    float s = a * a;
    float r = a * (((((-0.0121323213173444 * s + 0.0536813784310406) * s - 0.1173503194786851) * s
        + 0.1938924977115610) * s - 0.3326756418091246) * s + 0.9999793128310355);
    r = ay > ax ? 0.5 * PI - r : r;
    r = x < 0.0 ? PI - r : r;
    return y < 0.0 ? -r : r;
}

// (the scales are products: a division by a constant is a real division too)
vec2 shape_uv(vec3 p, int region) {
    float t = P.tiling;
    if (SHAPE == SHAPE_SPHERE) {
        float phi = atan2_1div(p.x, p.z);
        float theta = acos(clamp(p.y / length(p), -1.0, 1.0));
        float s = t * (1.0 / PI);
        return vec2(s * (phi + PI), s * theta);
    }
    if (SHAPE == SHAPE_CUBE) {
        vec3 q = 0.5 * t * (p + 1.0), r = 0.5 * t * (1.0 - p);
        if (region == 0) return vec2(q.x, q.z);
        if (region == 1) return vec2(q.x, r.z);
        if (region == 2) return vec2(q.x, r.y);
        if (region == 3) return vec2(r.x, r.y);
        if (region == 4) return vec2(r.z, r.y);
        return vec2(q.z, r.y);
    }
    if (SHAPE == SHAPE_CYLINDER) {
        float inv_r = 3.0 * t * (1.0 / (2.0 * PI));  // 1 / repeat_length()
        if (region == 0) {
            float phi = atan2_1div(p.x, p.z);
            return vec2(inv_r * (phi + PI), (1.0 - p.y) * inv_r);
        }
        if (region == 1) return vec2(p.x + 1.0, p.z + 1.0) * inv_r;
        return vec2(p.x + 1.0, 1.0 - p.z) * inv_r;
    }
    float phi = atan2_1div(p.x, p.z);
    float psi = atan2_1div(p.y, length(p.xz) - 1.0);
    float s = t * (1.0 / (2.0 * PI));
    return vec2(7.0 * s * (phi + PI), 2.0 * s * mod(0.5 * PI - psi, 2.0 * PI));
}

// The region's tangent frame at p: T (+u), B (+v, = T x N), N (outward).
void shape_frame(vec3 p, int region, out vec3 T, out vec3 B, out vec3 N) {
    if (SHAPE == SHAPE_CUBE) {
        if (region == 0) { T = vec3(1, 0, 0); B = vec3(0, 0, 1); N = vec3(0, 1, 0); }
        else if (region == 1) { T = vec3(1, 0, 0); B = vec3(0, 0, -1); N = vec3(0, -1, 0); }
        else if (region == 2) { T = vec3(1, 0, 0); B = vec3(0, -1, 0); N = vec3(0, 0, 1); }
        else if (region == 3) { T = vec3(-1, 0, 0); B = vec3(0, -1, 0); N = vec3(0, 0, -1); }
        else if (region == 4) { T = vec3(0, 0, -1); B = vec3(0, -1, 0); N = vec3(1, 0, 0); }
        else { T = vec3(0, 0, 1); B = vec3(0, -1, 0); N = vec3(-1, 0, 0); }
        return;
    }
    if (SHAPE == SHAPE_CYLINDER && region != 0) {
        T = vec3(1, 0, 0);
        B = region == 1 ? vec3(0, 0, 1) : vec3(0, 0, -1);
        N = region == 1 ? vec3(0, 1, 0) : vec3(0, -1, 0);
        return;
    }
    // (no trigonometry: cos phi = z / rho, sin phi = x / rho; cos psi, sin psi likewise)
    float rho = length(p.xz);
    vec2 cs = rho > 1e-20 ? p.zx / rho : vec2(1.0, 0.0);  // (cos phi, sin phi)
    T = vec3(cs.x, 0.0, -cs.y);
    if (SHAPE == SHAPE_SPHERE) {
        N = normalize(p);
    } else if (SHAPE == SHAPE_CYLINDER) {
        N = vec3(cs.y, 0.0, cs.x);
    } else {
        vec2 q = vec2(rho - 1.0, p.y);
        vec2 c = normalize(q);  // (cos psi, sin psi)
        N = vec3(c.x * cs.y, c.y, c.x * cs.x);
    }
    B = cross(T, N);
}

// World length of one uv unit along T and along B at p (the mapping's local scale): R times
// the horizontal radius on the sphere, R on every cube face, ...
vec2 shape_metric(vec3 p, int region) {
    float R = repeat_length();
    if (SHAPE == SHAPE_SPHERE) return R * vec2(length(p.xz), length(p));
    if (SHAPE == SHAPE_CYLINDER && region == 0) return R * vec2(length(p.xz), 1.0);
    if (SHAPE == SHAPE_TORUS) {
        float rho = length(p.xz);
        return R * vec2(rho / (1.0 + TORUS_TUBE), length(vec2(rho - 1.0, p.y)) / TORUS_TUBE);
    }
    return vec2(R);
}
#endif
