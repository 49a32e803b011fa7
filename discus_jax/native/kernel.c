/*
 * Native CPU batch kernel of discus_jax: the ``inertial`` formulation integrated by
 * integrating-factor (Lawson) RK4, one step exactly as the XLA kernel takes it
 * (throw.throw_program, solvers.InertialLawsonRK4.advance, solvers.kahan.kahan_add,
 * contact.hermite_ground_contact).
 *
 * State per throw (inertial frame, SI, Z down): position, velocity, angular momentum H,
 * symmetry axis n. With the air-relative velocity v = vel - wind, W = n.v, v_p = v - W n,
 * h = sqrt(|v_p|^2 + eps^2), |v| = sqrt(|v|^2 + eps^2), alpha = atan2(W, h):
 *
 *     d pos = vel
 *     d vel = (-q S CD |v| v + q S |v|^2 CL (sin(a) e - cos(a) n)) / m + g e_z,  e = v_p / h
 *     d H   = q S w |v|^2 CM (n x e)
 *     d n   = ((H - H0) x n) / I_L         (the rotation about H0 / I_L taken exactly)
 *
 * (CD, CL, CM) are read from the throw's own node curve over |AoA| (piecewise linear, or a
 * natural cubic spline with the node second derivatives given), CD even and CL, CM odd in
 * the AoA; the curve is blended per throw on the Python side (aero.prepare), so this file
 * knows nothing of the interpolant across geometries. Hysteresis: the flow separates when
 * |alpha| > stall and reattaches when |alpha| < reattach; while separated the falling branch
 * is read. The switch is located inside the step (throw._threshold_crossing: the quadratic
 * through |alpha| at the last three step ends, which also finds a graze, over the threshold
 * and back within one step) and such a step is redone as two, split there: the old state's
 * coefficients before the crossing, the new state's after it.
 *
 * Lawson RK4 step of size h (H0 = H at the step's start, w = H0 / I_L, E(t) = exp(t [w x])
 * by Rodrigues' formula, n = E(t) m): classical RK4 on (pos, vel, H, m) with k1 reused
 * from the previous step's end, the increments added with Kahan compensation (pos, vel,
 * H), then n = E(h) m. Ground contact: cubic Hermite interpolation of the position
 * inside the step that reaches Z >= 0, 8 Newton iterations.
 *
 * Layout: structure of arrays over blocks of LANES throws; a lane whose throw has landed
 * (or reached its step bound) writes its outputs and takes the next throw of the batch
 * (an atomic counter shared by the threads), so lanes do not idle until the last throw;
 * once none is left the lane is parked (park_lane: held still by a zero step), and a block
 * stops when all its lanes are parked.
 * Compiled with DISCUS_DOUBLE for float64 (libm atan2/sin), without for float32
 * (vectorizable atan and sin polynomials, about 1 ulp).
 *
 * Vectorization (float32): each step variant is a few loops over the lanes that the compiler
 * vectorizes (tests/test_native_build.py checks gcc's report for AVX2, AVX-512 and NEON):
 * branch-free lane bodies (selects, computed both ways, which -fno-trapping-math lets gcc
 * if-convert without AVX-512 masks), the per-lane table and grid reads as gathers, no loop
 * inside a lane body (a non-uniform AoA grid is read through a cell index, grid_cell), and
 * the rare flow-state split scalar, outside the vector passes. The results do not depend on
 * the vector width: every operation is the scalar IEEE one (benchmarks/kernel_bits.py
 * compares two builds bit for bit).
 */
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifdef DISCUS_DOUBLE
typedef double real;
#define SUFFIX(name) name##_f64
#define SQRT sqrt
#define FABS fabs
#else
typedef float real;
#define SUFFIX(name) name##_f32
#define SQRT sqrtf
#define FABS fabsf
#endif

#ifndef LANES
#define LANES 32
#endif

#define ALWAYS_INLINE static inline __attribute__((always_inline))
#define NORM_EPS2 ((real)1e-18) /* aero._NORM_EPS ** 2 */
#define RAD2DEG ((real)57.29577951308232)

/* ------------------------------------------------------------------ special functions */

#ifdef DISCUS_DOUBLE
ALWAYS_INLINE real atan2_xpos(real y, real x) { return atan2(y, x); }
ALWAYS_INLINE real sin_pos(real x) { return sin(x); }
#else
/* atan2(y, x) for x > 0 (Cephes atanf on [0, 1] after the octant swap). */
ALWAYS_INLINE real atan2_xpos(real y, real x) {
    real ay = fabsf(y);
    int swap = ay > x;
    real num = swap ? x : ay, den = swap ? ay : x;
    real r = num / den;
    int big = r > 0.41421356237309503f;
    real ub = (r - 1.0f) / (r + 1.0f); /* computed unconditionally: selects, no branches */
    real u = big ? ub : r;
    real z = u * u;
    real t = (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * u + u;
    t = big ? 0.78539816339744831f + t : t;
    t = swap ? 1.5707963267948966f - t : t;
    return y < 0 ? -t : t;
}

/* sin(x) for x >= 0: Cody-Waite reduction by pi/2, Cephes sinf/cosf polynomials. */
ALWAYS_INLINE real sin_pos(real x) {
    int k = (int)(x * 0.63661977236758134f + 0.5f);
    real kf = (real)k;
    real r = (x - kf * 1.5703125f) - kf * 4.837512969970703125e-4f;
    r = r - kf * 7.54978995489188216e-8f;
    real z = r * r;
    real s = r + r * z * ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f);
    real c = 1.0f - 0.5f * z + z * z * ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f);
    real v = (k & 1) ? c : s;
    return (k & 2) ? -v : v;
}
#endif

ALWAYS_INLINE real sinc_pos(real x) {
    real q = sin_pos(x) / (x == (real)0 ? (real)1 : x);
    return x == (real)0 ? (real)1 : q;
}

/* rotations.rodrigues_coefficients: a = t sinc(theta), b = t^2/2 sinc(theta/2)^2, theta = |w| t. */
ALWAYS_INLINE void rodrigues(real w2, real tau, real *a, real *b) {
    real theta = SQRT(w2 + (real)1e-30) * tau;
    real s2 = sinc_pos((real)0.5 * theta);
    *a = tau * sinc_pos(theta);
    *b = (real)0.5 * tau * tau * (s2 * s2);
}

/* rotations.rotate_about: v + a w x v + b w x (w x v). */
ALWAYS_INLINE void rotate(real wx, real wy, real wz, real a, real b, real *x, real *y, real *z) {
    real vx = *x, vy = *y, vz = *z;
    real c1x = wy * vz - wz * vy, c1y = wz * vx - wx * vz, c1z = wx * vy - wy * vx;
    real c2x = wy * c1z - wz * c1y, c2y = wz * c1x - wx * c1z, c2z = wx * c1y - wy * c1x;
    *x = (vx + a * c1x) + b * c2x;
    *y = (vy + a * c1y) + b * c2y;
    *z = (vz + a * c1z) + b * c2z;
}

/* ------------------------------------------------------------------ problem and block */

typedef struct {
    int64_t n;
    const real *y0;        /* [n, 12] release states */
    const real *prm;       /* [n, NPRM] per-throw constants */
    const int32_t *maxs;   /* [n] step bound */
    const real *curves;    /* [n, TS]: [branch][values, d2][A][3] */
    const real *grid;      /* [A] AoA nodes (deg), ascending */
    const real *gpad;      /* [A + CELL_NODES] the nodes, then +inf (non-uniform grids) */
    const int32_t *cbase;  /* [ncell] nodes in the cells before each cell (non-uniform grids) */
    real cscale;           /* cells per degree (non-uniform grids) */
    int A, ts, nv, uniform, ncell;
    int aero, hyst, spline;
    real rho, g, wx, wy, wz;
    real *out;             /* [n, 5]: landed, x, y, t, max height */
    int32_t *steps;        /* [n] steps taken */
    int64_t next;          /* next throw to hand out (atomic) */
} Ctx;

enum { P_MASS, P_IL, P_W, P_H, P_STALL, P_REATTACH, NPRM };

/* What a step changes of a lane: position, velocity, angular momentum H, axis n, the Kahan
 * compensations of the first three, and k1 (the derivative of velocity and H at the state). */
#define LANE_FIELDS(X)                                                                                             \
    X(px) X(py) X(pz) X(vx) X(vy) X(vz) X(hx) X(hy) X(hz) X(nx) X(ny) X(nz) X(cpx) X(cpy) X(cpz) X(cvx) X(cvy) X(cvz) \
    X(chx) X(chy) X(chz) X(dvx) X(dvy) X(dvz) X(dhx) X(dhy) X(dhz)
#define FIELD_ONE(f) real f;
#define FIELD_ALL(f) real f[LANES];
typedef struct {
    LANE_FIELDS(FIELD_ONE)
} Lane;
typedef struct {
    LANE_FIELDS(FIELD_ALL)
} Lanes;
#undef FIELD_ONE
#undef FIELD_ALL

typedef struct {
    Lanes s;  /* the state */
    Lanes s0; /* the state at the step's start (with hysteresis all of it, else position and velocity) */
    real zmin[LANES], h[LANES], inv_m[LANES], inv_il[LANES], w[LANES], qs[LANES];
    real stall[LANES], reattach[LANES];
    real aoa[LANES], aoap[LANES], anew[LANES]; /* |AoA| at the last step ends [deg] */
    real frac[LANES];                          /* where |AoA| crosses its threshold in the step */
    int32_t step[LANES], maxs[LANES], sep[LANES], landed[LANES], flip[LANES];
    int64_t idx[LANES];
    real *tab; /* [LANES, ts] */
} Block;

ALWAYS_INLINE Lane get_lane(const Lanes *S, int j) {
    Lane L;
#define GET(f) L.f = S->f[j];
    LANE_FIELDS(GET)
#undef GET
    return L;
}

ALWAYS_INLINE void put_lane(Lanes *S, int j, const Lane *L) {
#define PUT(f) S->f[j] = L->f;
    LANE_FIELDS(PUT)
#undef PUT
}

/* Loop-invariant view of the lane tables (locals, so the table reads vectorize as gathers). */
typedef struct {
    const real *tab;      /* [LANES, ts] */
    const real *grid;     /* [A] */
    const real *gpad;     /* [A + CELL_NODES] */
    const int32_t *cbase; /* [ncell] */
    int ts, A, boff;      /* lane stride, nodes, offset of the falling branch */
    int ncell;            /* cells of the non-uniform grid's index */
    real g0, gl, dg;      /* first and last node, uniform spacing */
    real cscale;          /* cells per degree */
} Tab;

ALWAYS_INLINE Tab tab_view(const Ctx *C, const Block *B) {
    Tab T = {.tab = B->tab, .grid = C->grid, .gpad = C->gpad, .cbase = C->cbase,
             .ts = C->ts, .A = C->A, .boff = C->nv * C->A * 3, .ncell = C->ncell,
             .g0 = C->grid[0], .gl = C->grid[C->A - 1], .dg = C->grid[1] - C->grid[0], .cscale = C->cscale};
    return T;
}

/* The non-uniform grid's index (set up by grid_index): cell(a) = trunc((a - g0) * cscale),
 * clamped to ncell - 1, is monotone in a >= g0; so every node in a cell before a's lies below
 * a and every node in a later cell above it, and the count of nodes <= a is cbase[cell(a)]
 * (the nodes in earlier cells) plus the comparisons with the at most CELL_NODES nodes in a's
 * cell (gpad: +inf past the last node). The count is exactly the linear scan's, with no loop
 * over the nodes: the lane loops vectorize. */
#ifndef CELL_NODES
#define CELL_NODES 2
#endif
#define MAX_CELLS (1 << 16)

ALWAYS_INLINE int grid_cell(real a, real g0, real cscale, int ncell) {
    int c = (int)((a - g0) * cscale);
    return c > ncell - 1 ? ncell - 1 : c;
}

/* Grid modes of the lookup: index arithmetic on a uniform grid, the cell index of a non-uniform
 * one, or (a non-uniform grid too dense for the cell index, see grid_index) the count over all
 * nodes. The three give the same interval and weights. */
enum { GRID_CELLS = 0, GRID_UNIFORM = 1, GRID_SCAN = 2 };

/* (CD, CL, CM) at |AoA| = a on lane j's curve (aero._lookup_linear / _lookup_spline). */
ALWAYS_INLINE void lookup(const Tab T, int j, int sep, real a, real *c3, const int grid, const int spline,
                          const int hyst) {
    const int A = T.A;
    /* clamp to the grid; a NaN AoA (a lane whose state has blown up) reads the first node
     * instead of an index computed from NaN */
    a = a > T.g0 ? (a < T.gl ? a : T.gl) : T.g0;
    int i;
    real t, hh = 0;
    if (grid == GRID_UNIFORM) {
        real s = (a - T.g0) / T.dg;
        i = (int)s;
        i = i > A - 2 ? A - 2 : i;
        t = s - (real)i;
        if (spline) hh = T.grid[i + 1] - T.grid[i];
    } else {
        int cnt = 0;
        if (grid == GRID_CELLS) {
            int b = T.cbase[grid_cell(a, T.g0, T.cscale, T.ncell)];
            cnt = b;
            for (int r = 0; r < CELL_NODES; r++) cnt += T.gpad[b + r] <= a; /* unrolled: a constant count */
        } else {
            for (int k = 0; k < A; k++) cnt += T.grid[k] <= a;
        }
        i = cnt - 1; /* >= 0: grid[0] <= a */
        i = i > A - 2 ? A - 2 : i;
        hh = T.grid[i + 1] - T.grid[i];
        t = (a - T.grid[i]) / hh;
    }
    int off = j * T.ts + (hyst ? (sep ? T.boff : 0) : 0) + 3 * i;
    const real *v = T.tab;
    real u = (real)1 - t;
    if (!spline) {
        c3[0] = v[off] * u + v[off + 3] * t;
        c3[1] = v[off + 1] * u + v[off + 4] * t;
        c3[2] = v[off + 2] * u + v[off + 5] * t;
    } else {
        int zo = off + A * 3;
        real k6 = hh * hh / (real)6;
        real pu = u * u * u - u, pt = t * t * t - t;
        c3[0] = (u * v[off] + t * v[off + 3]) + k6 * (pu * v[zo] + pt * v[zo + 3]);
        c3[1] = (u * v[off + 1] + t * v[off + 4]) + k6 * (pu * v[zo + 1] + pt * v[zo + 4]);
        c3[2] = (u * v[off + 2] + t * v[off + 5]) + k6 * (pu * v[zo + 2] + pt * v[zo + 5]);
    }
}

/* ------------------------------------------------------------------ the step's record (tangents)
 *
 * The tangent kernel (below, "tangents") takes each step twice: a vector pass over the lanes runs the
 * forward step itself (these very functions, with a record pointer ``rec``; the forward variants pass
 * NULL, which the compiler folds away) and writes what the tangents need of it, per lane (stride
 * LANES); then a pass per lane carries the tangents over that record. Fields of one derivative
 * evaluation (deriv) at offset ``D_*`` from its stage's base, the step's own at ``S_*``. */
enum {
    D_R = 0,    /* air-relative velocity r (3) */
    D_N = 3,    /* axis n (3) */
    D_S = 6,    /* slow momentum s (3) */
    D_SN = 9,   /* s x n (3) */
    D_E = 12,   /* e / h, the unit in-plane direction (3) */
    D_RH = 15,  /* r / |v| (3) */
    D_UL = 18,  /* e sin(a) - n cos(a), the lift direction (3) */
    D_F = 21,   /* force / mass... the force f before 1 / m (3) */
    D_NE = 24,  /* n x e (3) */
    D_WN = 27,  /* W = n . r */
    D_IH,       /* 1 / h */
    D_AWN,      /* d alpha / d W [deg] */
    D_AHP,      /* d alpha / d h [deg] */
    D_SD,       /* d CD / d alpha, d CL / d alpha, d CM / d alpha [1/deg] (signed as used) */
    D_SL,
    D_SM,
    D_U,        /* the curve's weights at this AoA: u, t of the node values, k6 pu, k6 pt of the */
    D_T,        /* spline's second derivatives (the tangent of a node value enters with them) */
    D_ZU,
    D_ZT,
    D_SGN,      /* sign of alpha */
    D_ISP,      /* 1 / |v| */
    D_SIN,
    D_COS,
    D_SPEED,
    D_CD,
    D_CL,
    D_CM,
    D_QV2,
    D_KD,
    D_KL,
    D_KM,
    D_CI,       /* the node index into the lane's curve (3 i, as a real) */
    NDREC
};
/* The step: H at its start (3), the rotations E(h/2) and E(h) as matrices (9 each; their
 * inverses are their transposes), each of the step's seven rotations' derivative with
 * respect to the rotation vector (9 each), the zmin update (0 kept, 1 took z, 2 took the
 * ground), then the four derivative evaluations (k2, k3, k4 and the end one, the next k1). */
enum { S_H = 0, S_RH = 3, S_RF = 12, S_L = 21, S_Z = 84, S_D = 85 };
#define S_DER(k) (S_D + (k) * NDREC)
#define NREC (S_D + 4 * NDREC)
#define RW(f, v) (rec[(f) * LANES + j] = (v))

/* What the tangents need of the lookup at |AoA| = a (lookup's interval and weights, computed
 * alike): the slopes of (CD, CL, CM) in alpha (0 where the AoA is clamped to the grid), the
 * weights of the node values (and second derivatives) and the node index. */
ALWAYS_INLINE void lookup_rec(const Tab T, int j, int sep, real a, real sgn, real *rec, const int grid, const int spline,
                              const int hyst) {
    const int A = T.A;
    const real inside = (a > T.g0 && a < T.gl) ? (real)1 : (real)0;
    a = a > T.g0 ? (a < T.gl ? a : T.gl) : T.g0;
    int i;
    real t, hh = 0, dtda;
    if (grid == GRID_UNIFORM) {
        real s = (a - T.g0) / T.dg;
        i = (int)s;
        i = i > A - 2 ? A - 2 : i;
        t = s - (real)i;
        if (spline) hh = T.grid[i + 1] - T.grid[i];
        dtda = (real)1 / T.dg;
    } else {
        int cnt = 0;
        if (grid == GRID_CELLS) {
            int b = T.cbase[grid_cell(a, T.g0, T.cscale, T.ncell)];
            cnt = b;
            for (int r = 0; r < CELL_NODES; r++) cnt += T.gpad[b + r] <= a;
        } else {
            for (int k = 0; k < A; k++) cnt += T.grid[k] <= a;
        }
        i = cnt - 1;
        i = i > A - 2 ? A - 2 : i;
        hh = T.grid[i + 1] - T.grid[i];
        t = (a - T.grid[i]) / hh;
        dtda = (real)1 / hh;
    }
    const int cb = (hyst ? (sep ? T.boff : 0) : 0) + 3 * i;
    /* one int offset into the lane tables, as lookup's: a pointer moved by two ints (T.tab + j ts + cb) is no
     * base-plus-index address gcc can gather from (one reason the recording pass stayed scalar: RPASS_VARIANT) */
    const real *v = T.tab;
    const int o = j * T.ts + cb, zo = o + A * 3;
    const real u = (real)1 - t, k = inside * dtda;
    real sd = (v[o + 3] - v[o]) * k, sl = (v[o + 4] - v[o + 1]) * k, sm = (v[o + 5] - v[o + 2]) * k;
    real zu = 0, zt = 0;
    if (spline) {
        const real k6 = hh * hh / (real)6;
        const real gu = -((real)3 * u * u - (real)1) * k6, gt = ((real)3 * t * t - (real)1) * k6;
        sd += (gu * v[zo] + gt * v[zo + 3]) * k;
        sl += (gu * v[zo + 1] + gt * v[zo + 4]) * k;
        sm += (gu * v[zo + 2] + gt * v[zo + 5]) * k;
        zu = k6 * (u * u * u - u);
        zt = k6 * (t * t * t - t);
    }
    RW(D_SD, sd * sgn); /* CD even: d CD(|a|) / d a = CD' sgn; CL, CM odd: CL(|a|) sgn has slope CL' */
    RW(D_SL, sl);
    RW(D_SM, sm);
    RW(D_U, u);
    RW(D_T, t);
    RW(D_ZU, zu);
    RW(D_ZT, zt);
    RW(D_CI, (real)cb);
}

/* dynamics.inertial_derivative without the position part (d pos = vel): velocity (vx, vy,
 * vz), slow momentum (sx, sy, sz) = H - H0 (or H), axis n. Writes d vel, d H, d n and the
 * AoA [deg] (alpha_out); with ``update`` the flow state is updated from that AoA first (hysteresis). */
ALWAYS_INLINE void deriv(const Ctx *C, const Block *B, const Tab T, int j, real vx, real vy, real vz, real sx, real sy, real sz,
                         real nx, real ny, real nz, int *sep, int update, real *dv, real *dh, real *dn,
                         real *alpha_out, real *rec, const int aero, const int grid, const int spline, const int hyst) {
    real rx = vx - C->wx, ry = vy - C->wy, rz = vz - C->wz;
    real wn = rx * nx + ry * ny + rz * nz;
    real ex = rx - nx * wn, ey = ry - ny * wn, ez = rz - nz * wn;
    real hp = SQRT((ex * ex + ey * ey + ez * ez) + NORM_EPS2);
    real alpha = RAD2DEG * atan2_xpos(wn, hp);
    *alpha_out = alpha;
    if (aero) {
        real a = FABS(alpha);
        if (hyst && update) {
            int s = *sep;
            *sep = s ? (a >= B->reattach[j]) : (a > B->stall[j]);
        }
        real c3[3];
        lookup(T, j, *sep, a, c3, grid, spline, hyst);
        real sgn = alpha < 0 ? (real)-1 : (real)1;
        real cd = c3[0], cl = c3[1] * sgn, cm = c3[2] * sgn;
        real speed = SQRT((rx * rx + ry * ry + rz * rz) + NORM_EPS2);
        real qs = B->qs[j];
        real ih = (real)1 / hp;
        ex *= ih;
        ey *= ih;
        ez *= ih;
        real sin_a = wn / speed, cos_a = hp / speed;
        real q_v2 = qs * speed * speed;
        real kd = -qs * cd * speed;
        real kl = q_v2 * cl;
        real km = q_v2 * B->w[j] * cm;
        real fx = rx * kd + (ex * sin_a + -cos_a * nx) * kl;
        real fy = ry * kd + (ey * sin_a + -cos_a * ny) * kl;
        real fz = rz * kd + (ez * sin_a + -cos_a * nz) * kl;
        real im = B->inv_m[j];
        dv[0] = fx * im;
        dv[1] = fy * im;
        dv[2] = fz * im + C->g;
        dh[0] = (ny * ez - nz * ey) * km;
        dh[1] = (nz * ex - nx * ez) * km;
        dh[2] = (nx * ey - ny * ex) * km;
        if (rec) {
            const real d2 = wn * wn + hp * hp;
            RW(D_R, rx), RW(D_R + 1, ry), RW(D_R + 2, rz);
            RW(D_E, ex), RW(D_E + 1, ey), RW(D_E + 2, ez);
            RW(D_WN, wn), RW(D_IH, ih);
            RW(D_AWN, RAD2DEG * hp / d2), RW(D_AHP, -RAD2DEG * wn / d2);
            lookup_rec(T, j, *sep, a, sgn, rec, grid, spline, hyst);
            RW(D_SGN, sgn);
            const real isp = (real)1 / speed;
            RW(D_RH, rx * isp), RW(D_RH + 1, ry * isp), RW(D_RH + 2, rz * isp);
            RW(D_UL, ex * sin_a - cos_a * nx), RW(D_UL + 1, ey * sin_a - cos_a * ny), RW(D_UL + 2, ez * sin_a - cos_a * nz);
            RW(D_F, fx), RW(D_F + 1, fy), RW(D_F + 2, fz);
            RW(D_NE, ny * ez - nz * ey), RW(D_NE + 1, nz * ex - nx * ez), RW(D_NE + 2, nx * ey - ny * ex);
            RW(D_ISP, isp), RW(D_SIN, sin_a), RW(D_COS, cos_a), RW(D_SPEED, speed);
            RW(D_CD, cd), RW(D_CL, cl), RW(D_CM, cm);
            RW(D_QV2, q_v2), RW(D_KD, kd), RW(D_KL, kl), RW(D_KM, km);
        }
    } else {
        dv[0] = 0;
        dv[1] = 0;
        dv[2] = C->g;
        dh[0] = dh[1] = dh[2] = 0;
    }
    real il = B->inv_il[j];
    dn[0] = (sy * nz - sz * ny) * il;
    dn[1] = (sz * nx - sx * nz) * il;
    dn[2] = (sx * ny - sy * nx) * il;
    if (rec) {
        RW(D_N, nx), RW(D_N + 1, ny), RW(D_N + 2, nz);
        RW(D_S, sx), RW(D_S + 1, sy), RW(D_S + 2, sz);
        RW(D_SN, sy * nz - sz * ny), RW(D_SN + 1, sz * nx - sx * nz), RW(D_SN + 2, sx * ny - sy * nx);
    }
}

/* d a / d w2 and d b / d w2 of rodrigues (times 2: the derivative in w is 2 w^T times these):
 * with g(x) = sinc'(x) / x = (x cos x - sin x) / x^3 (its series below 1/4),
 * da/dw2 = tau^3 g(theta) / 2 and db/dw2 = tau^4 sinc(theta/2) g(theta/2) / 8. */
#ifdef DISCUS_DOUBLE
ALWAYS_INLINE real cos_pos(real x) { return cos(x); }
#else
/* cos(x) for x >= 0: sin_pos's reduction and polynomials, the quadrant one further. */
ALWAYS_INLINE real cos_pos(real x) {
    int k = (int)(x * 0.63661977236758134f + 0.5f);
    real kf = (real)k;
    real r = (x - kf * 1.5703125f) - kf * 4.837512969970703125e-4f;
    r = r - kf * 7.54978995489188216e-8f;
    real z = r * r;
    real s = r + r * z * ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f);
    real c = 1.0f - 0.5f * z + z * z * ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f);
    real v = (k & 1) ? s : c;
    return ((k + 1) & 2) ? -v : v;
}
#endif

ALWAYS_INLINE real sinc_d_over_x(real x) {
    real z = x * x;
    real series = (real)-1 / 3 + z * ((real)1 / 30 + z * ((real)-1 / 840 + z * ((real)1 / 45360)));
    real xs = x < (real)0.25 ? (real)1 : x; /* both computed: selects */
    real exact = (xs * cos_pos(xs) - sin_pos(xs)) / (xs * xs * xs);
    return x < (real)0.25 ? series : exact;
}

ALWAYS_INLINE void rodrigues_d(real w2, real tau, real *da2, real *db2) {
    real theta = SQRT(w2 + (real)1e-30) * tau;
    real t3 = tau * tau * tau;
    *da2 = t3 * sinc_d_over_x(theta);
    *db2 = (real)0.25 * t3 * tau * sinc_pos((real)0.5 * theta) * sinc_d_over_x((real)0.5 * theta);
}

/* E = I + a [w x] + b [w x]^2 = (1 - b w2) I + b w w^T + a [w x], row-major into the record at f. */
ALWAYS_INLINE void rec_rotation(real *rec, int j, int f, real wx, real wy, real wz, real w2, real a, real b) {
    const real dg = (real)1 - b * w2;
    RW(f + 0, dg + b * wx * wx), RW(f + 1, b * wx * wy - a * wz), RW(f + 2, b * wx * wz + a * wy);
    RW(f + 3, b * wy * wx + a * wz), RW(f + 4, dg + b * wy * wy), RW(f + 5, b * wy * wz - a * wx);
    RW(f + 6, b * wz * wx - a * wy), RW(f + 7, b * wz * wy + a * wx), RW(f + 8, dg + b * wz * wz);
}

/* The derivative of rotate(w, a(w2), b(w2), v) in w, row-major into the record at f:
 * q w^T - [P x] + b (w . v) I with c1 = w x v, c2 = w x c1, q = a2' c1 + b2' c2 - b v,
 * P = a v + b c1 (a2', b2': rodrigues_d; the inverse rotation: -a, -a2'). */
ALWAYS_INLINE void rec_rotation_d(real *rec, int j, int f, real wx, real wy, real wz, real a, real b, real da2, real db2,
                                  real vx, real vy, real vz) {
    const real c1x = wy * vz - wz * vy, c1y = wz * vx - wx * vz, c1z = wx * vy - wy * vx;
    const real c2x = wy * c1z - wz * c1y, c2y = wz * c1x - wx * c1z, c2z = wx * c1y - wy * c1x;
    const real qx = da2 * c1x + db2 * c2x - b * vx, qy = da2 * c1y + db2 * c2y - b * vy,
               qz = da2 * c1z + db2 * c2z - b * vz;
    const real px = a * vx + b * c1x, py = a * vy + b * c1y, pz = a * vz + b * c1z;
    const real bo = b * (wx * vx + wy * vy + wz * vz);
    RW(f + 0, qx * wx + bo), RW(f + 1, qx * wy + pz), RW(f + 2, qx * wz - py);
    RW(f + 3, qy * wx - pz), RW(f + 4, qy * wy + bo), RW(f + 5, qy * wz + px);
    RW(f + 6, qz * wx + py), RW(f + 7, qz * wy - px), RW(f + 8, qz * wz + bo);
}

/* One Lawson RK4 advance of lane j's state L over ``h`` with flow state ``sep``, in place, from
 * the state and its k1 (dv, dh: the derivative at the start): solvers.InertialLawsonRK4.advance
 * (the rotation about the start's H0 over this h) with the Kahan sums carried on. */
ALWAYS_INLINE void advance_lane(const Ctx *C, const Block *B, const Tab T, int j, Lane *L, const real h, int sep,
                                real *rec, const int aero, const int grid, const int spline, const int hyst) {
    const real hh = (real)0.5 * h;
    const real vx = L->vx, vy = L->vy, vz = L->vz;
    const real Hx = L->hx, Hy = L->hy, Hz = L->hz;
    const real nx = L->nx, ny = L->ny, nz = L->nz;
    const real k1v[3] = {L->dvx, L->dvy, L->dvz}, k1h[3] = {L->dhx, L->dhy, L->dhz};
    const real il = B->inv_il[j];
    const real ox = Hx * il, oy = Hy * il, oz = Hz * il;
    const real w2 = ox * ox + oy * oy + oz * oz;
    real ah, bh, af, bf, adum;
    rodrigues(w2, hh, &ah, &bh);
    rodrigues(w2, h, &af, &bf);
    real dah = 0, dbh = 0, daf = 0, dbf = 0;
    if (rec) {
        rodrigues_d(w2, hh, &dah, &dbh);
        rodrigues_d(w2, h, &daf, &dbf);
        RW(S_H, Hx), RW(S_H + 1, Hy), RW(S_H + 2, Hz);
        rec_rotation(rec, j, S_RH, ox, oy, oz, w2, ah, bh);
        rec_rotation(rec, j, S_RF, ox, oy, oz, w2, af, bf);
    }
#define REC_ROT(k, A_, B_, DA, DB, X, Y, Z) \
    if (rec) rec_rotation_d(rec, j, S_L + 9 * (k), ox, oy, oz, A_, B_, DA, DB, X, Y, Z)

    /* k2 at y + h/2 k1 (k1's m-part is 0) */
    real k2p[3] = {vx + hh * k1v[0], vy + hh * k1v[1], vz + hh * k1v[2]}, k2v[3], k2h[3], k2n[3];
    {
        real mhx = Hx + hh * k1h[0], mhy = Hy + hh * k1h[1], mhz = Hz + hh * k1h[2];
        real mx = nx, my = ny, mz = nz;
        REC_ROT(0, ah, bh, dah, dbh, mx, my, mz);
        rotate(ox, oy, oz, ah, bh, &mx, &my, &mz);
        deriv(C, B, T, j, k2p[0], k2p[1], k2p[2], mhx - Hx, mhy - Hy, mhz - Hz, mx, my, mz, &sep, 0, k2v, k2h, k2n, &adum,
              rec ? rec + S_DER(0) * LANES : NULL, aero, grid, spline, hyst);
        REC_ROT(1, -ah, bh, -dah, dbh, k2n[0], k2n[1], k2n[2]);
        rotate(ox, oy, oz, -ah, bh, &k2n[0], &k2n[1], &k2n[2]);
    }
    /* k3 at y + h/2 k2 */
    real k3p[3] = {vx + hh * k2v[0], vy + hh * k2v[1], vz + hh * k2v[2]}, k3v[3], k3h[3], k3n[3];
    {
        real mhx = Hx + hh * k2h[0], mhy = Hy + hh * k2h[1], mhz = Hz + hh * k2h[2];
        real mx = nx + hh * k2n[0], my = ny + hh * k2n[1], mz = nz + hh * k2n[2];
        REC_ROT(2, ah, bh, dah, dbh, mx, my, mz);
        rotate(ox, oy, oz, ah, bh, &mx, &my, &mz);
        deriv(C, B, T, j, k3p[0], k3p[1], k3p[2], mhx - Hx, mhy - Hy, mhz - Hz, mx, my, mz, &sep, 0, k3v, k3h, k3n, &adum,
              rec ? rec + S_DER(1) * LANES : NULL, aero, grid, spline, hyst);
        REC_ROT(3, -ah, bh, -dah, dbh, k3n[0], k3n[1], k3n[2]);
        rotate(ox, oy, oz, -ah, bh, &k3n[0], &k3n[1], &k3n[2]);
    }
    /* k4 at y + h k3 */
    real k4p[3] = {vx + h * k3v[0], vy + h * k3v[1], vz + h * k3v[2]}, k4v[3], k4h[3], k4n[3];
    {
        real mhx = Hx + h * k3h[0], mhy = Hy + h * k3h[1], mhz = Hz + h * k3h[2];
        real mx = nx + h * k3n[0], my = ny + h * k3n[1], mz = nz + h * k3n[2];
        REC_ROT(4, af, bf, daf, dbf, mx, my, mz);
        rotate(ox, oy, oz, af, bf, &mx, &my, &mz);
        deriv(C, B, T, j, k4p[0], k4p[1], k4p[2], mhx - Hx, mhy - Hy, mhz - Hz, mx, my, mz, &sep, 0, k4v, k4h, k4n, &adum,
              rec ? rec + S_DER(2) * LANES : NULL, aero, grid, spline, hyst);
        REC_ROT(5, -af, bf, -daf, dbf, k4n[0], k4n[1], k4n[2]);
        rotate(ox, oy, oz, -af, bf, &k4n[0], &k4n[1], &k4n[2]);
    }
    const real h6 = h / (real)6;
#define KAHAN(Y, CMP, K1, K2, K3, K4)                                  \
    do {                                                               \
        real inc_ = h6 * ((K1) + (real)2 * ((K2) + (K3)) + (K4));      \
        real a_ = inc_ - L->CMP;                                       \
        real t_ = L->Y + a_;                                           \
        L->CMP = (t_ - L->Y) - a_;                                     \
        L->Y = t_;                                                     \
    } while (0)
    KAHAN(px, cpx, vx, k2p[0], k3p[0], k4p[0]);
    KAHAN(py, cpy, vy, k2p[1], k3p[1], k4p[1]);
    KAHAN(pz, cpz, vz, k2p[2], k3p[2], k4p[2]);
    KAHAN(vx, cvx, k1v[0], k2v[0], k3v[0], k4v[0]);
    KAHAN(vy, cvy, k1v[1], k2v[1], k3v[1], k4v[1]);
    KAHAN(vz, cvz, k1v[2], k2v[2], k3v[2], k4v[2]);
    KAHAN(hx, chx, k1h[0], k2h[0], k3h[0], k4h[0]);
    KAHAN(hy, chy, k1h[1], k2h[1], k3h[1], k4h[1]);
    KAHAN(hz, chz, k1h[2], k2h[2], k3h[2], k4h[2]);
#undef KAHAN
    /* m -> n = E(h) m (the m-part has no compensation) */
    real mx = nx + h6 * ((real)0 + (real)2 * (k2n[0] + k3n[0]) + k4n[0]);
    real my = ny + h6 * ((real)0 + (real)2 * (k2n[1] + k3n[1]) + k4n[1]);
    real mz = nz + h6 * ((real)0 + (real)2 * (k2n[2] + k3n[2]) + k4n[2]);
    REC_ROT(6, af, bf, daf, dbf, mx, my, mz);
#undef REC_ROT
    rotate(ox, oy, oz, af, bf, &mx, &my, &mz);
    L->nx = mx;
    L->ny = my;
    L->nz = mz;
}

/* The derivative at lane j's state L with flow state ``sep`` into its k1 (dv, dh); returns the AoA [deg]. */
ALWAYS_INLINE real end_deriv(const Ctx *C, const Block *B, const Tab T, int j, Lane *L, int sep, real *rec,
                             const int aero, const int grid, const int spline, const int hyst) {
    real dv[3], dh[3], dn[3], alpha;
    deriv(C, B, T, j, L->vx, L->vy, L->vz, L->hx, L->hy, L->hz, L->nx, L->ny, L->nz, &sep, 0, dv, dh, dn, &alpha, rec, aero,
          grid, spline, hyst);
    L->dvx = dv[0];
    L->dvy = dv[1];
    L->dvz = dv[2];
    L->dhx = dh[0];
    L->dhy = dh[1];
    L->dhz = dh[2];
    return alpha;
}

/* throw._threshold_crossing: where |AoA| crosses ``thr`` inside a step, from |AoA| at the last
 * three step ends (ap, a0, a1 at s = -1, 0, 1; the chord where ``quadratic`` is 0). Returns s
 * in [0, 1]; a graze (a0 and a1 on the same side of thr while the quadratic crosses it between)
 * where *graze <= 1. (Selects of reals, no logic on comparisons: gcc vectorizes those.) */
ALWAYS_INLINE real threshold_crossing(real ap, real a0, real a1, real thr, int quadratic, real *graze) {
    real bq = quadratic ? (real)0.5 * (a1 - ap) : a1 - a0;
    real cq = quadratic ? (real)0.5 * (a1 + ap) - a0 : (real)0;
    real c0 = a0 - thr;
    real disc = bq * bq - (real)4 * cq * c0;
    real root = SQRT(disc > (real)0 ? disc : (real)0);
    real qq = (real)-0.5 * (bq + (bq >= (real)0 ? root : -root));
    real d1 = qq / (cq != (real)0 ? cq : (real)1), d2 = c0 / (qq != (real)0 ? qq : (real)1);
    real r1 = cq != (real)0 ? d1 : (real)2;
    real r2 = qq != (real)0 ? d2 : (real)2;
    r1 = r1 >= (real)0 ? r1 : (real)2; /* r1 in [0, 1] and disc >= 0, else 2 */
    r1 = r1 <= (real)1 ? r1 : (real)2;
    r1 = disc >= (real)0 ? r1 : (real)2;
    r2 = r2 >= (real)0 ? r2 : (real)2;
    r2 = r2 <= (real)1 ? r2 : (real)2;
    r2 = disc >= (real)0 ? r2 : (real)2;
    real s = r1 < r2 ? r1 : r2;
    real side0 = a0 > thr ? (real)1 : (real)0, side1 = a1 > thr ? (real)1 : (real)0;
    *graze = side0 == side1 ? s : (real)2;
    real chord = c0 / (a0 != a1 ? a0 - a1 : (real)1);
    chord = chord > (real)0 ? (chord < (real)1 ? chord : (real)1) : (real)0;
    return s <= (real)1 ? s : chord;
}

/* The landing test and step count at the end of a step (after the split, with hysteresis). */
ALWAYS_INLINE void close_lane(Block *B, int j) {
    real z1 = B->s.pz[j];
    int hit = z1 >= (real)0;
    real zc = hit ? (real)0 : z1;
    B->zmin[j] = B->zmin[j] < zc ? B->zmin[j] : zc;
    B->landed[j] = hit;
    B->step[j] += 1;
}

/* One step of lane j (throw_program's advance; the start state is kept in B->s0 before it).
 * Without hysteresis: the Lawson RK4 step and the end derivative (the next k1), then the
 * landing test. With hysteresis, the first of the passes of a step: the step taken with the
 * old flow state; then decide_lane sets the new state from |AoA|, split_lane redoes the step
 * where it flips, and close_lane takes the landing test. */
ALWAYS_INLINE void step_lane(const Ctx *C, Block *B, const Tab T, int j, const int aero, const int grid, const int spline,
                             const int hyst) {
    const int sep = B->sep[j];
    Lane L = get_lane(&B->s, j);
    advance_lane(C, B, T, j, &L, B->h[j], sep, NULL, aero, grid, spline, hyst);
    real alpha = end_deriv(C, B, T, j, &L, sep, NULL, aero, grid, spline, hyst);
    put_lane(&B->s, j, &L);
    if (hyst)
        B->anew[j] = FABS(alpha);
    else
        close_lane(B, j);
}

/* The flow state after a hysteresis step (throw_program's advance): from |AoA| at the step's
 * end, or flipped by a graze; marks the lane for split_lane where it changes (returned). */
ALWAYS_INLINE int decide_lane(Block *B, int j) {
    const int sep = B->sep[j];
    const real a1 = B->anew[j], a0 = B->aoa[j], ap = B->aoap[j];
    const real re = B->reattach[j], st = B->stall[j];
    real graze;
    real s = threshold_crossing(ap, a0, a1, sep ? re : st, B->step[j] > 0, &graze);
    /* it flips by a graze, else where |AoA| is past the threshold of the other state: in 0/1
     * arithmetic (selects here would be threaded into branches with their own stores, which
     * gcc cannot if-convert without masked stores, e.g. on NEON) */
    const real sf = (real)sep;
    const real below_re = a1 >= re ? (real)0 : (real)1, above_st = a1 > st ? (real)1 : (real)0;
    const real past = sf * below_re + ((real)1 - sf) * above_st;
    const real gz = graze <= (real)1 ? (real)1 : (real)0;
    const int flip = (int)(gz + past - gz * past);
    B->flip[j] = flip;
    B->frac[j] = s;
    B->sep[j] = sep + flip - 2 * sep * flip;
    B->aoap[j] = a0;
    B->aoa[j] = a1;
    return flip;
}

/* A step whose flow state flips, redone as two from its start: s h with the old state (k1 the
 * start derivative), the derivative there with the new state, (1 - s) h with the new state,
 * and the end derivative with the new state (the next k1). */
ALWAYS_INLINE void split_lane(const Ctx *C, Block *B, const Tab T, int j, const int aero, const int grid,
                              const int spline, const int hyst) {
    const int sep1 = B->sep[j], sep0 = !sep1;
    const real s = B->frac[j], h = B->h[j];
    Lane L = get_lane(&B->s0, j);
    advance_lane(C, B, T, j, &L, s * h, sep0, NULL, aero, grid, spline, hyst);
    end_deriv(C, B, T, j, &L, sep1, NULL, aero, grid, spline, hyst);
    advance_lane(C, B, T, j, &L, ((real)1 - s) * h, sep1, NULL, aero, grid, spline, hyst);
    const real a = FABS(end_deriv(C, B, T, j, &L, sep1, NULL, aero, grid, spline, hyst));
    put_lane(&B->s, j, &L);
    B->aoa[j] = a;
}

/* The steps that flip, split one lane at a time. Scalar on purpose: a flip is rare (about 1.6 %
 * of the lane-steps of GA-box throws, 0.1 % near the sweet spot), and a vector pass over the
 * lanes for the few that flip cost more (99.9 against 76.9 CPU-ns per step, u_lin_h on Zen 3,
 * benchmarks/kernel_bits.py); it also contracted the products into FMAs in another order than
 * this scalar code does, so moved results by an ulp. Hence also no vectorizing here. */
#if defined(__clang__)
#define NO_VECTORIZE _Pragma("clang loop vectorize(disable)")
#elif defined(__GNUC__) && __GNUC__ >= 14
#define NO_VECTORIZE _Pragma("GCC novector")
#else
#define NO_VECTORIZE
#endif
#define SPLIT_VARIANT(NAME, AERO, GRID, SPLINE)                                                                   \
    __attribute__((noinline)) static void NAME(const Ctx *restrict C, Block *restrict B, const Tab T) {          \
        NO_VECTORIZE for (int j = 0; j < LANES; j++) if (B->flip[j]) split_lane(C, B, T, j, AERO, GRID, SPLINE, 1); \
    }
SPLIT_VARIANT(split_u_lin, 1, GRID_UNIFORM, 0)
SPLIT_VARIANT(split_u_spl, 1, GRID_UNIFORM, 1)
SPLIT_VARIANT(split_n_lin, 1, GRID_CELLS, 0)
SPLIT_VARIANT(split_n_spl, 1, GRID_CELLS, 1)
SPLIT_VARIANT(split_scan_lin, 1, GRID_SCAN, 0)
SPLIT_VARIANT(split_scan_spl, 1, GRID_SCAN, 1)
#undef SPLIT_VARIANT
ALWAYS_INLINE void no_split(const Ctx *C, Block *B, const Tab T) { (void)C, (void)B, (void)T; }

/* One specialized step function per model variant (constants fold the flags), each a vector
 * loop over the lanes (restrict lets the table and grid reads be gathers that do not alias the
 * lane state). With hysteresis, three vector passes, the step with the old flow state, the new
 * state (decide_lane), the landing test (close_lane), and between the last two the split of the
 * steps that flip (SPLIT, only when one does). */
#define STEP_VARIANT(NAME, AERO, GRID, SPLINE, HYST, SPLIT)                                                   \
    static void NAME(const Ctx *restrict C, Block *restrict B, const real *restrict tab, const real *restrict grid, \
                     const real *restrict gpad, const int32_t *restrict cbase) {                             \
        Tab T = tab_view(C, B);                                                                              \
        T.tab = tab, T.grid = grid, T.gpad = gpad, T.cbase = cbase;                                          \
        if (HYST)                                                                                            \
            memcpy(&B->s0, &B->s, sizeof(Lanes));                                                            \
        else { /* what the ground contact needs */                                                           \
            memcpy(B->s0.px, B->s.px, sizeof B->s.px), memcpy(B->s0.py, B->s.py, sizeof B->s.py);            \
            memcpy(B->s0.pz, B->s.pz, sizeof B->s.pz), memcpy(B->s0.vx, B->s.vx, sizeof B->s.vx);            \
            memcpy(B->s0.vy, B->s.vy, sizeof B->s.vy), memcpy(B->s0.vz, B->s.vz, sizeof B->s.vz);            \
        }                                                                                                    \
        for (int j = 0; j < LANES; j++) step_lane(C, B, T, j, AERO, GRID, SPLINE, HYST);                     \
        if (HYST) {                                                                                          \
            int flips = 0;                                                                                   \
            for (int j = 0; j < LANES; j++) flips |= decide_lane(B, j);                                      \
            if (flips) SPLIT(C, B, T);                                                                       \
            for (int j = 0; j < LANES; j++) close_lane(B, j);                                                \
        }                                                                                                    \
    }
/* the nine step variants (tests/test_native_build.py checks that each of their loops vectorizes) */
STEP_VARIANT(step_vacuum, 0, GRID_UNIFORM, 0, 0, no_split)
STEP_VARIANT(step_u_lin, 1, GRID_UNIFORM, 0, 0, no_split)
STEP_VARIANT(step_u_lin_h, 1, GRID_UNIFORM, 0, 1, split_u_lin)
STEP_VARIANT(step_u_spl, 1, GRID_UNIFORM, 1, 0, no_split)
STEP_VARIANT(step_u_spl_h, 1, GRID_UNIFORM, 1, 1, split_u_spl)
STEP_VARIANT(step_n_lin, 1, GRID_CELLS, 0, 0, no_split)
STEP_VARIANT(step_n_lin_h, 1, GRID_CELLS, 0, 1, split_n_lin)
STEP_VARIANT(step_n_spl, 1, GRID_CELLS, 1, 0, no_split)
STEP_VARIANT(step_n_spl_h, 1, GRID_CELLS, 1, 1, split_n_spl)
/* non-uniform grids whose nodes even MAX_CELLS cells do not separate (scalar: a loop over the nodes) */
STEP_VARIANT(step_scan_lin, 1, GRID_SCAN, 0, 0, no_split)
STEP_VARIANT(step_scan_lin_h, 1, GRID_SCAN, 0, 1, split_scan_lin)
STEP_VARIANT(step_scan_spl, 1, GRID_SCAN, 1, 0, no_split)
STEP_VARIANT(step_scan_spl_h, 1, GRID_SCAN, 1, 1, split_scan_spl)
#undef STEP_VARIANT

typedef void (*step_fn)(const Ctx *restrict, Block *restrict, const real *restrict, const real *restrict,
                        const real *restrict, const int32_t *restrict);

static step_fn pick_step(const Ctx *C) {
    static const step_fn table[3][2][2] = {{{step_n_lin, step_n_lin_h}, {step_n_spl, step_n_spl_h}},
                                           {{step_u_lin, step_u_lin_h}, {step_u_spl, step_u_spl_h}},
                                           {{step_scan_lin, step_scan_lin_h}, {step_scan_spl, step_scan_spl_h}}};
    if (!C->aero) return step_vacuum;
    const int grid = C->uniform ? GRID_UNIFORM : (C->ncell > 0 ? GRID_CELLS : GRID_SCAN);
    return table[grid][C->spline ? 1 : 0][C->hyst ? 1 : 0];
}

/* ------------------------------------------------------------------ lanes: start and finish */

static void load_lane(const Ctx *C, Block *B, int j, int64_t i, int64_t id) {
    const real *y = C->y0 + i * 12, *p = C->prm + i * NPRM;
    Lanes *S = &B->s;
    S->px[j] = y[0], S->py[j] = y[1], S->pz[j] = y[2];
    S->vx[j] = y[3], S->vy[j] = y[4], S->vz[j] = y[5];
    S->hx[j] = y[6], S->hy[j] = y[7], S->hz[j] = y[8];
    S->nx[j] = y[9], S->ny[j] = y[10], S->nz[j] = y[11];
    S->cpx[j] = S->cpy[j] = S->cpz[j] = S->cvx[j] = S->cvy[j] = S->cvz[j] = S->chx[j] = S->chy[j] = S->chz[j] = 0;
    B->s0.px[j] = y[0], B->s0.py[j] = y[1], B->s0.pz[j] = y[2];
    B->s0.vx[j] = y[3], B->s0.vy[j] = y[4], B->s0.vz[j] = y[5];
    B->zmin[j] = y[2] < (real)0 ? y[2] : (real)0;
    B->h[j] = p[P_H];
    B->inv_m[j] = (real)1 / p[P_MASS];
    B->inv_il[j] = (real)1 / p[P_IL];
    B->w[j] = p[P_W];
    real half_w = (real)0.5 * p[P_W];
    B->qs[j] = (real)0.5 * C->rho * ((real)3.141592653589793 * (half_w * half_w));
    B->stall[j] = p[P_STALL];
    B->reattach[j] = p[P_REATTACH];
    B->step[j] = 0;
    B->maxs[j] = C->maxs[i];
    B->landed[j] = 0;
    B->idx[j] = id;
    memcpy(B->tab + (size_t)j * C->ts, C->curves + i * C->ts, sizeof(real) * C->ts);
    /* release derivative; the flow state from the release AoA (attached before it) */
    int sep = 0;
    real dv[3], dh[3], dn[3], alpha;
    const Tab T = tab_view(C, B);
    /* (the grid mode: the lookup is the same in each) */
    deriv(C, B, T, j, y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], &sep, 1, dv, dh, dn, &alpha, NULL, C->aero,
          C->uniform ? GRID_UNIFORM : GRID_SCAN, C->spline, C->hyst);
    B->sep[j] = sep;
    B->aoa[j] = B->aoap[j] = FABS(alpha);
    B->flip[j] = 0;
    S->dvx[j] = dv[0], S->dvy[j] = dv[1], S->dvz[j] = dv[2];
    S->dhx[j] = dh[0], S->dhy[j] = dh[1], S->dhz[j] = dh[2];
}

/* A lane with no throw (the batch's tail, or more lanes than throws): parked on throw 0's
 * release state with step 0, so the vectorized step leaves it exactly as it is (zero
 * increments, identity rotation, no flow switch) and it never computes on a landed or
 * blown-up state; its results are never written. */
static void park_lane(const Ctx *C, Block *B, int j) {
    load_lane(C, B, j, 0, -1);
    B->h[j] = 0;
}

/* contact.hermite_ground_contact: the root s in [0, 1] of Z(s) = 0 on the step's cubic Hermite
 * (Z0 = z0, Z1 = z1, h Z'0 = m0, h Z'1 = m1), 8 Newton iterations from the chord's root. */
ALWAYS_INLINE real hermite_root(real z0, real z1, real m0, real m1) {
    real dz = z1 - z0;
    real s = -z0 / (dz != (real)0 ? dz : (real)1);
    s = s < 0 ? 0 : (s > 1 ? 1 : s);
    for (int it = 0; it < 8; it++) {
        real s2 = s * s, s3 = s * s * s;
        real b00 = 2 * s3 - 3 * s2 + 1, b10 = s3 - 2 * s2 + s, b01 = -2 * s3 + 3 * s2, b11 = s3 - s2;
        real z = b00 * z0 + b10 * m0 + b01 * z1 + b11 * m1;
        real d = (6 * s2 - 6 * s) * z0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * z1 + (3 * s2 - 2 * s) * m1;
        d = FABS(d) > (real)1e-12 ? d : (real)1e-12;
        s = s - z / d;
        s = s < 0 ? 0 : (s > 1 ? 1 : s);
    }
    return s;
}

/* contact.hermite_ground_contact and the outputs of throw_program's finish. */
static void finish_lane(const Ctx *C, const Block *B, int j) {
    int64_t i = B->idx[j];
    real h = B->h[j];
    const Lanes *S = &B->s, *S0 = &B->s0;
    real z0 = S0->pz[j], z1 = S->pz[j], m0 = h * S0->vz[j], m1 = h * S->vz[j];
    real s = hermite_root(z0, z1, m0, m1);
    real s2 = s * s, s3 = s * s * s;
    real b00 = 2 * s3 - 3 * s2 + 1, b10 = s3 - 2 * s2 + s, b01 = -2 * s3 + 3 * s2, b11 = s3 - s2;
    real xl = b00 * S0->px[j] + b10 * (h * S0->vx[j]) + b01 * S->px[j] + b11 * (h * S->vx[j]);
    real yl = b00 * S0->py[j] + b10 * (h * S0->vy[j]) + b01 * S->py[j] + b11 * (h * S->vy[j]);
    int landed = B->landed[j];
    real t_end = (real)B->step[j] * h;
    real *o = C->out + i * 5;
    o[0] = (real)landed;
    o[1] = landed ? xl : S->px[j];
    o[2] = landed ? yl : S->py[j];
    o[3] = landed ? t_end - ((real)1 - s) * h : t_end;
    o[4] = -B->zmin[j];
    C->steps[i] = B->step[j];
}

/* ------------------------------------------------------------------ threads */

static int64_t take(Ctx *C) { return __atomic_fetch_add(&C->next, 1, __ATOMIC_RELAXED); }

static void *worker(void *arg) {
    Ctx *C = (Ctx *)arg;
    Block *B = (Block *)aligned_alloc(64, (sizeof(Block) + 63) / 64 * 64);
    if (!B) return (void *)1;
    B->tab = (real *)malloc(sizeof(real) * (size_t)LANES * (size_t)C->ts);
    if (!B->tab) {
        free(B);
        return (void *)1;
    }
    int active = 0;
    for (int j = 0; j < LANES; j++) {
        int64_t i = take(C);
        if (i < C->n) {
            load_lane(C, B, j, i, i);
            active++;
        } else {
            park_lane(C, B, j);
        }
    }
    const step_fn step = pick_step(C);
    while (active > 0) {
        step(C, B, B->tab, C->grid, C->gpad, C->cbase);
        for (int j = 0; j < LANES; j++) {
            if (B->idx[j] < 0 || !(B->landed[j] || B->step[j] >= B->maxs[j])) continue;
            finish_lane(C, B, j);
            int64_t i = take(C);
            if (i < C->n) {
                load_lane(C, B, j, i, i);
            } else {
                park_lane(C, B, j);
                active--;
            }
        }
    }
    free(B->tab);
    free(B);
    return NULL;
}

/* The cell index of a non-uniform grid (see grid_cell): the fewest cells, a power of two from
 * 2 up to MAX_CELLS, with at most CELL_NODES nodes in any cell, the cells of the nodes computed
 * as the lookup computes an AoA's. Sets C->ncell (0: none; the lookup scans all nodes), C->cscale,
 * C->cbase and C->gpad (allocated here into *gpad, *cbase). None where the compiler may evaluate
 * floats in excess precision (x87), since a node's cell and an AoA's might then be rounded
 * differently. Returns -1 when out of memory. */
static int grid_index(Ctx *C, real **gpad, int32_t **cbase) {
    const int A = C->A;
    const real *g = C->grid;
    C->ncell = 0;
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0
    return 0;
#endif
    const real span = g[A - 1] - g[0];
    if (!(span > (real)0)) return 0;
    int32_t *cell = (int32_t *)malloc(sizeof(int32_t) * (size_t)A);
    if (!cell) return -1;
    for (int m = 2; m <= MAX_CELLS; m *= 2) {
        const real sc = (real)m / span;
        int most = 0, run = 0;
        for (int k = 0; k < A; k++) {
            cell[k] = grid_cell(g[k], g[0], sc, m);
            run = (k > 0 && cell[k] == cell[k - 1]) ? run + 1 : 1;
            most = run > most ? run : most;
        }
        if (most > CELL_NODES) continue;
        *cbase = (int32_t *)malloc(sizeof(int32_t) * (size_t)m);
        *gpad = (real *)malloc(sizeof(real) * (size_t)(A + CELL_NODES));
        if (!*cbase || !*gpad) {
            free(cell);
            return -1;
        }
        for (int c = 0, k = 0; c < m; c++) {
            while (k < A && cell[k] < c) k++;
            (*cbase)[c] = k;
        }
        for (int k = 0; k < A + CELL_NODES; k++) (*gpad)[k] = k < A ? g[k] : (real)INFINITY;
        C->ncell = m, C->cscale = sc, C->cbase = *cbase, C->gpad = *gpad;
        break;
    }
    free(cell);
    return 0;
}

/* Simulate n throws. Returns 0 on success. */
int SUFFIX(discus_simulate)(int64_t n, int threads, const real *y0, const real *prm, const int32_t *maxs,
                            const real *curves, const real *grid, int A, int uniform, int aero, int hyst, int spline,
                            real rho, real g, real wx, real wy, real wz, real *out, int32_t *steps) {
    if (n <= 0) return 0;
    if (A < 2) return 2;
    Ctx C;
    C.n = n, C.y0 = y0, C.prm = prm, C.maxs = maxs, C.curves = curves, C.grid = grid;
    C.A = A, C.uniform = uniform, C.aero = aero, C.hyst = hyst, C.spline = spline;
    C.nv = spline ? 2 : 1;
    C.ts = (hyst ? 2 : 1) * C.nv * A * 3;
    C.rho = rho, C.g = g, C.wx = wx, C.wy = wy, C.wz = wz;
    C.out = out, C.steps = steps, C.next = 0;
    C.gpad = grid, C.cbase = NULL, C.cscale = 0, C.ncell = 0;
    real *gpad = NULL;
    int32_t *cbase = NULL;
    if (aero && !uniform && grid_index(&C, &gpad, &cbase) != 0) {
        free(gpad);
        free(cbase);
        return 1;
    }
    if (threads < 1) threads = 1;
    int64_t per = (n + LANES - 1) / LANES;
    if (threads > per) threads = (int)per;
    pthread_t tid[256];
    if (threads > 256) threads = 256;
    int started = 0, rc = 0;
    for (int k = 1; k < threads; k++) {
        if (pthread_create(&tid[k], NULL, worker, &C) != 0) break;
        started++;
    }
    if (worker(&C) != NULL) rc = 1;
    for (int k = 1; k <= started; k++) {
        void *r = NULL;
        pthread_join(tid[k], &r);
        if (r != NULL) rc = 1;
    }
    free(gpad);
    free(cbase);
    return rc;
}

int SUFFIX(discus_lanes)(void) { return LANES; }

/* The cells of the index a non-uniform grid gets (0: the lookup scans the nodes; -1: out of memory). */
int SUFFIX(discus_grid_cells)(const real *grid, int A) {
    if (A < 2) return 0;
    Ctx C;
    memset(&C, 0, sizeof C);
    C.grid = grid, C.A = A;
    real *gpad = NULL;
    int32_t *cbase = NULL;
    int rc = grid_index(&C, &gpad, &cbase);
    free(gpad);
    free(cbase);
    return rc != 0 ? -1 : C.ncell;
}

/* ================================================================== tangents (forward-mode derivatives)
 *
 * discus_tangents: the throws of discus_simulate with the tangents of up to TDIR directions
 * carried along (dual numbers per lane: for each state component a tangent per direction), at
 * the throws' own fixed step (the step's tangent is not carried: a fixed step has none, and the
 * per-throw step rule is piecewise constant, so this is the derivative of the flight at the
 * throw's step, as the XLA kernel's derivative is). The directions are seeded by the caller
 * through the inputs' tangents: of the release state (dy0 [n, 12, nd]), of the per-throw
 * constants (dprm [n, NPRM, nd]: mass, I_L and the width enter; the step, stall and reattach
 * angles do not) and of the coefficient curve (dcurves [n, TS, nd], every value of the node table,
 * the spline's second derivatives included), so a direction may be a design variable (the
 * package seeds the 14 of Table 1 with the Jacobians of its JAX-side inputs) or a node value
 * of the curve (calibration). Outputs: the tangents of the landing x, y, time and the maximum
 * height (dout [n, 4, nd]); the landed flag and the step count have none.
 *
 * A step is taken twice over (TSTEP_VARIANT): a vector pass over the lanes runs the forward step
 * with the record pointer (RPASS_VARIANT: step_lane's functions, recording what the tangents need,
 * S_*, D_*), the lane itself is stepped by step_lane (so the primal values are those of
 * discus_simulate, bit for bit), then the tangent pass (TPASS_VARIANT) carries the tangents over
 * that record: for each direction a vector loop over the lanes (tangent_step), as the forward
 * step's, the tangents held in structure of arrays (TLanes):
 *
 *   stage inputs        dr = dv + c dk,  ds = c dkH,  dm = E dn' + L dw   (dw = dH / I_L + H d(1/I_L))
 *   deriv (D_*)         dW = dr.n + r.dn, de = dr - W dn - n dW, dh = e.de, d alpha = a_W dW + a_h dh,
 *                       dC = C'(alpha) d alpha + (u dC_i + t dC_i+1 [+ k6 (pu dZ_i + pt dZ_i+1)]),
 *                       and the product rule through speed, sin a, cos a, q v^2, drag, lift, moment;
 *                       dn = ((ds x n + s x dn) / I_L + (s x n) d(1/I_L))
 *   rotation            d(E(w) v) = E dv + L dw, L = d(E(w) v)/dw (rec_rotation_d)
 *   sums                the RK4 increments' tangents added with Kahan compensation, as the XLA
 *                       kernel's tangents are (its kahan_add differentiated)
 *   ground contact      implicit in the root: ds = -(dZ(s)) / Z'(s) with the Hermite basis at s, then
 *                       dx = B(s) . dX + X'(s) ds, dt = h ds (hermite_root's s held by the 8 Newton
 *                       iterations' convergence)
 *   max height          the tangent of the lowest Z taken (S_Z)
 *
 * Hysteresis is not covered (its split fraction's tangent would need the step's tangent): status 3.
 *
 * Cost (issue 23, float32, AVX2, Zen 3, 2 threads, load 0.75; the C entry point alone on 2,048 releases,
 * 3/4 near the sweet spot, with the first 1, 10 and 14 of the design variables' directions): a step with
 * nd directions costs about 2 + 0.39 nd forward steps (2.4, 5.9 and 7.8 forward trajectories' time): the
 * recording pass and the repeated forward step about 2, each direction 0.39, 0.48 for the 4 on which the
 * curve depends (its gathers); on one thread, load 1.1: 3.5, 7.4 and 11.2, i.e. 0.43 and 0.95 (the same
 * run's main-branch kernel: 22 at 14 directions). A linearized step has about as many multiply-adds as the primal step (which
 * has atan2, sqrt, divisions and the lookup besides), so forward mode with 14 directions costs at least
 * about 1 + 14 x 0.4 = 6.6 forward trajectories whatever the layout, and this kernel's 7.8: gradients at
 * F / 8 for a forward rate F. A reverse (adjoint) pass for the 4 outputs over a stored record (NREC reals
 * per lane-step, every step kept) would cost about 2 + 4 x (0.4 to 0.6) forward steps: F / 4 at best.
 */
#ifndef TDIR
#define TDIR 16
#endif

/* The tangents of a block's lanes, in structure of arrays as the state is (Lanes): [component]
 * [direction][lane], so one direction's values of a component over the LANES lanes are contiguous, as
 * the record's fields are (rec[f * LANES + j]). The tangent pass (TPASS_VARIANT) is then, for each
 * direction, one loop over the lanes whose body is a whole step's tangent of one lane in one direction
 * (tangent_step: scalar code, as step_lane's is), and the compiler vectorizes that loop over the lanes,
 * as it does the forward step's: every record value, constant and tangent a contiguous vector load, the
 * curves' tangents a gather (their node index is per lane). Directions are independent (each its own
 * dual number), so the loop over them runs to nd, not TDIR. (Before, issue 23's first version: a scalar
 * loop over the lanes and the TDIR directions of one lane as the vector, every record value a broadcast
 * and TDIR directions computed whatever nd: 20 to 40 times the forward cost at 14 directions, Zen 3.) */
#define TV3(f) real f[3][TDIR][LANES];
typedef struct {
    TV3(p) TV3(v) TV3(H) TV3(n) /* state */
    TV3(cp) TV3(cv) TV3(ch)     /* Kahan compensations */
    TV3(k1v) TV3(k1h)           /* k1: derivative of velocity and H */
    TV3(p0) TV3(v0)             /* position and velocity at the step's start */
    real im[TDIR][LANES], il[TDIR][LANES], qs[TDIR][LANES], w[TDIR][LANES]; /* 1/m, 1/I_L, q S, width */
    real zmin[TDIR][LANES];
} __attribute__((aligned(64))) TLanes;
#undef TV3
/* TLanes as rows of LANES (every field is [..][LANES]): for clearing one lane. */
#define TROWS ((int)(sizeof(TLanes) / (sizeof(real) * LANES)))

typedef struct {
    TLanes t;
    int32_t cnz[TDIR][LANES]; /* lane j's curve has a nonzero tangent in direction d (tload_lane) */
    real zmin0[LANES];        /* the lowest point before the step */
    real *ctab; /* [LANES, ts, TDIR] the curves' tangents */
    real *rec;  /* [NREC, LANES] */
} TBlock;

typedef struct {
    Ctx c;
    int nd;
    const real *dy0, *dprm, *dcurves;
    real *dout;
} TCtx;

#define RR(f) rec[(f) * LANES + j]
#define TT(f, c) t->f[c][d][j]

/* out = E din + L dw, one direction of lane j (E: the record's matrix at fe, transposed for the
 * inverse rotation; L at fl). */
ALWAYS_INLINE void rot_t(const real *rec, int j, int fe, int transpose, int fl, const real din[3], const real dw[3],
                         real out[3]) {
    for (int r = 0; r < 3; r++) {
        const real e0 = transpose ? RR(fe + r) : RR(fe + 3 * r);
        const real e1 = transpose ? RR(fe + 3 + r) : RR(fe + 3 * r + 1);
        const real e2 = transpose ? RR(fe + 6 + r) : RR(fe + 3 * r + 2);
        out[r] = (e0 * din[0] + e1 * din[1] + e2 * din[2]) +
                 (RR(fl + 3 * r) * dw[0] + RR(fl + 3 * r + 1) * dw[1] + RR(fl + 3 * r + 2) * dw[2]);
    }
}

/* The tangent of deriv in direction d (its record at rec, lane j): of d vel (ov) and d H (oh) from those
 * of r (dr), n (dn) and the constants; of d n (on, with want_n) from those of s (ds) and n. The curves'
 * tangents of lane j at the record's node index: ctab[(j ts + 3 i + k) TDIR + d] (ts: the lane's stride
 * in the curve, A its nodes). */
ALWAYS_INLINE void deriv_t(const Block *B, const TLanes *t, const real *ctab, const real *rec, int j, int d, int ts,
                           int A, const real dr[3], const real ds[3], const real dn[3], real ov[3], real oh[3],
                           real on[3], const int aero, const int spline, const int want_n, const int curve) {
    if (aero) {
        const real rx = RR(D_R), ry = RR(D_R + 1), rz = RR(D_R + 2);
        const real nx = RR(D_N), ny = RR(D_N + 1), nz = RR(D_N + 2);
        const real ex = RR(D_E), ey = RR(D_E + 1), ez = RR(D_E + 2);
        const real rhx = RR(D_RH), rhy = RR(D_RH + 1), rhz = RR(D_RH + 2);
        const real ulx = RR(D_UL), uly = RR(D_UL + 1), ulz = RR(D_UL + 2);
        const real fx = RR(D_F), fy = RR(D_F + 1), fz = RR(D_F + 2);
        const real nex = RR(D_NE), ney = RR(D_NE + 1), nez = RR(D_NE + 2);
        const real wn = RR(D_WN), ih = RR(D_IH), awn = RR(D_AWN), ahp = RR(D_AHP);
        const real sd = RR(D_SD), sl = RR(D_SL), sm = RR(D_SM), wu = RR(D_U), wt = RR(D_T), zu = RR(D_ZU), zt = RR(D_ZT);
        const real sgn = RR(D_SGN), isp = RR(D_ISP), sin_a = RR(D_SIN), cos_a = RR(D_COS), speed = RR(D_SPEED);
        const real cd = RR(D_CD), cl = RR(D_CL), cm = RR(D_CM);
        const real qv2 = RR(D_QV2), kd = RR(D_KD), kl = RR(D_KL), km = RR(D_KM);
        const real qs = B->qs[j], w = B->w[j], im = B->inv_m[j];
        const real sp2 = speed * speed, qsp2 = (real)2 * qs * speed, qw = qv2 * w;
        const int c0 = (j * ts + (int)RR(D_CI)) * TDIR + d, z0 = c0 + 3 * A * TDIR; /* 32-bit: gathers of 8 */
        const real drx = dr[0], dry = dr[1], drz = dr[2];
        const real dnx = dn[0], dny = dn[1], dnz = dn[2];
        const real dwn = (drx * nx + dry * ny + drz * nz) + (rx * dnx + ry * dny + rz * dnz);
        const real dex = drx - dnx * wn - nx * dwn, dey = dry - dny * wn - ny * dwn, dez = drz - dnz * wn - nz * dwn;
        const real dhp = ex * dex + ey * dey + ez * dez;
        const real dal = awn * dwn + ahp * dhp;
        /* the curve's own tangent (gathers); without ``curve`` (a direction no lane's curve depends on: 10 of
         * the 14 design variables) +0, the value the gathers of zeros give (nonnegative weights, and the
         * spline's -0 terms added to +0), so the result is the same bits */
        real gd = 0, gl = 0, gm = 0;
        if (curve) {
            gd = wu * ctab[c0 + 0 * TDIR] + wt * ctab[c0 + 3 * TDIR];
            gl = wu * ctab[c0 + 1 * TDIR] + wt * ctab[c0 + 4 * TDIR];
            gm = wu * ctab[c0 + 2 * TDIR] + wt * ctab[c0 + 5 * TDIR];
        }
        if (spline && curve) {
            gd += zu * ctab[z0 + 0 * TDIR] + zt * ctab[z0 + 3 * TDIR];
            gl += zu * ctab[z0 + 1 * TDIR] + zt * ctab[z0 + 4 * TDIR];
            gm += zu * ctab[z0 + 2 * TDIR] + zt * ctab[z0 + 5 * TDIR];
        }
        const real dcd = sd * dal + gd, dcl = sl * dal + sgn * gl, dcm = sm * dal + sgn * gm;
        const real dsp = rhx * drx + rhy * dry + rhz * drz;
        const real dqs = t->qs[d][j], dw = t->w[d][j], dim = t->im[d][j];
        const real dux = (dex - ex * dhp) * ih, duy = (dey - ey * dhp) * ih, duz = (dez - ez * dhp) * ih;
        const real dsin = (dwn - sin_a * dsp) * isp, dcos = (dhp - cos_a * dsp) * isp;
        const real dqv2 = dqs * sp2 + qsp2 * dsp;
        const real dkd = -((dqs * cd + qs * dcd) * speed + qs * cd * dsp);
        const real dkl = dqv2 * cl + qv2 * dcl;
        const real dkm = (dqv2 * w + qv2 * dw) * cm + qw * dcm;
        const real dlx = dux * sin_a + ex * dsin - dcos * nx - cos_a * dnx;
        const real dly = duy * sin_a + ey * dsin - dcos * ny - cos_a * dny;
        const real dlz = duz * sin_a + ez * dsin - dcos * nz - cos_a * dnz;
        const real dfx = drx * kd + rx * dkd + dlx * kl + ulx * dkl;
        const real dfy = dry * kd + ry * dkd + dly * kl + uly * dkl;
        const real dfz = drz * kd + rz * dkd + dlz * kl + ulz * dkl;
        ov[0] = dfx * im + fx * dim;
        ov[1] = dfy * im + fy * dim;
        ov[2] = dfz * im + fz * dim;
        const real dnex = (dny * ez - dnz * ey) + (ny * duz - nz * duy);
        const real dney = (dnz * ex - dnx * ez) + (nz * dux - nx * duz);
        const real dnez = (dnx * ey - dny * ex) + (nx * duy - ny * dux);
        oh[0] = dnex * km + nex * dkm;
        oh[1] = dney * km + ney * dkm;
        oh[2] = dnez * km + nez * dkm;
    } else {
        ov[0] = ov[1] = ov[2] = 0;
        oh[0] = oh[1] = oh[2] = 0;
    }
    if (want_n) {
        const real sx = RR(D_S), sy = RR(D_S + 1), sz = RR(D_S + 2);
        const real nx = RR(D_N), ny = RR(D_N + 1), nz = RR(D_N + 2);
        const real snx = RR(D_SN), sny = RR(D_SN + 1), snz = RR(D_SN + 2);
        const real il = B->inv_il[j];
        const real dsx = ds[0], dsy = ds[1], dsz = ds[2];
        const real dnx = dn[0], dny = dn[1], dnz = dn[2];
        const real dil = t->il[d][j];
        on[0] = ((dsy * nz - dsz * ny) + (sy * dnz - sz * dny)) * il + snx * dil;
        on[1] = ((dsz * nx - dsx * nz) + (sz * dnx - sx * dnz)) * il + sny * dil;
        on[2] = ((dsx * ny - dsy * nx) + (sx * dny - sy * dnx)) * il + snz * dil;
    }
}

/* One step's tangent of lane j in direction d from its record (advance_lane's stages): the body of the
 * tangent pass's loop over the lanes. Branch-free (the zmin update a select), so a parked lane (h = 0,
 * tangents cleared) computes along and keeps zero. */
ALWAYS_INLINE void tangent_step(const Block *B, TLanes *t, const real *ctab, const real *rec, int j, int d, int ts,
                                int A, const int aero, const int spline, const int curve) {
    const real h = B->h[j], hh = (real)0.5 * h, h6 = h / (real)6;
    const real il = B->inv_il[j], dil = t->il[d][j];
    const real Hx = RR(S_H), Hy = RR(S_H + 1), Hz = RR(S_H + 2);
    real v[3], H[3], n[3], k1v[3], k1h[3];
    for (int c = 0; c < 3; c++) {
        v[c] = TT(v, c), H[c] = TT(H, c), n[c] = TT(n, c), k1v[c] = TT(k1v, c), k1h[c] = TT(k1h, c);
        TT(p0, c) = TT(p, c), TT(v0, c) = v[c];
    }
    const real dw[3] = {H[0] * il + Hx * dil, H[1] * il + Hy * dil, H[2] * il + Hz * dil};
    real dr2[3], dr3[3], dr4[3], ds[3], dm[3], dnr[3];
    real k2v[3], k2h[3], k2n[3], k3v[3], k3h[3], k3n[3], k4v[3], k4h[3], k4n[3];
    /* k2 at y + h/2 k1 */
    for (int c = 0; c < 3; c++) dr2[c] = v[c] + hh * k1v[c], ds[c] = hh * k1h[c];
    rot_t(rec, j, S_RH, 0, S_L + 0, n, dw, dm);
    deriv_t(B, t, ctab, rec + S_DER(0) * LANES, j, d, ts, A, dr2, ds, dm, k2v, k2h, dnr, aero, spline, 1, curve);
    rot_t(rec, j, S_RH, 1, S_L + 9, dnr, dw, k2n);
    /* k3 at y + h/2 k2 */
    for (int c = 0; c < 3; c++) dr3[c] = v[c] + hh * k2v[c], ds[c] = hh * k2h[c], dnr[c] = n[c] + hh * k2n[c];
    rot_t(rec, j, S_RH, 0, S_L + 18, dnr, dw, dm);
    deriv_t(B, t, ctab, rec + S_DER(1) * LANES, j, d, ts, A, dr3, ds, dm, k3v, k3h, dnr, aero, spline, 1, curve);
    rot_t(rec, j, S_RH, 1, S_L + 27, dnr, dw, k3n);
    /* k4 at y + h k3 */
    for (int c = 0; c < 3; c++) dr4[c] = v[c] + h * k3v[c], ds[c] = h * k3h[c], dnr[c] = n[c] + h * k3n[c];
    rot_t(rec, j, S_RF, 0, S_L + 36, dnr, dw, dm);
    deriv_t(B, t, ctab, rec + S_DER(2) * LANES, j, d, ts, A, dr4, ds, dm, k4v, k4h, dnr, aero, spline, 1, curve);
    rot_t(rec, j, S_RF, 1, S_L + 45, dnr, dw, k4n);
    /* the increments, Kahan-compensated as the state's; m -> n */
    real p1[3], v1[3], H1[3], n1[3], k1v1[3], k1h1[3];
#define TKAHAN(Y, CMP, OUT, K1, K2, K3, K4)                              \
    do {                                                                 \
        const real inc_ = h6 * ((K1) + (real)2 * ((K2) + (K3)) + (K4));  \
        const real y_ = TT(Y, c), a_ = inc_ - TT(CMP, c);                \
        const real s_ = y_ + a_;                                         \
        TT(CMP, c) = (s_ - y_) - a_;                                     \
        TT(Y, c) = s_;                                                   \
        OUT[c] = s_;                                                     \
    } while (0)
    for (int c = 0; c < 3; c++) {
        TKAHAN(p, cp, p1, v[c], dr2[c], dr3[c], dr4[c]);
        TKAHAN(v, cv, v1, k1v[c], k2v[c], k3v[c], k4v[c]);
        TKAHAN(H, ch, H1, k1h[c], k2h[c], k3h[c], k4h[c]);
        dnr[c] = n[c] + h6 * ((real)2 * (k2n[c] + k3n[c]) + k4n[c]);
    }
#undef TKAHAN
    rot_t(rec, j, S_RF, 0, S_L + 54, dnr, dw, n1);
    /* the end derivative (the next k1) */
    deriv_t(B, t, ctab, rec + S_DER(3) * LANES, j, d, ts, A, v1, H1, n1, k1v1, k1h1, NULL, aero, spline, 0, curve);
    for (int c = 0; c < 3; c++) TT(n, c) = n1[c], TT(k1v, c) = k1v1[c], TT(k1h, c) = k1h1[c];
    /* the lowest point (S_Z: 0 kept, 1 took z, 2 took the ground) */
    const real zf = RR(S_Z), zm = t->zmin[d][j];
    t->zmin[d][j] = zf == (real)0 ? zm : (zf == (real)2 ? (real)0 : p1[2]);
}

/* The record of lane j's next step (S_*, D_*): the step taken once more on a copy of the lane, with the
 * record pointer, its result discarded. The lane itself is stepped by step_lane, the forward kernel's
 * own code (the recording copy differs from it only in what the compiler may contract into FMAs, so the
 * primal results stay the forward kernel's bit for bit; the record's values are within an ulp or so). */
ALWAYS_INLINE void record_lane(const Ctx *C, const Block *B, const Tab T, int j, real *rec, const int aero, const int grid,
                               const int spline) {
    const int sep = B->sep[j];
    Lane L = get_lane(&B->s, j);
    advance_lane(C, B, T, j, &L, B->h[j], sep, rec, aero, grid, spline, 0);
    end_deriv(C, B, T, j, &L, sep, rec + S_DER(3) * LANES, aero, grid, spline, 0);
}

/* The zmin update of the step just taken (S_Z: 0 kept, 1 took z, 2 took the ground), from the lowest
 * point before it (zmin0) and the new height. */
ALWAYS_INLINE void record_zmin(const Block *B, const real *zmin0, int j, real *rec) {
    const real z1 = B->s.pz[j];
    const real zc = z1 >= (real)0 ? (real)0 : z1;
    RW(S_Z, zmin0[j] < zc ? (real)0 : (z1 >= (real)0 ? (real)2 : (real)1));
}

/* The tangent pass of a step: for each of the nd directions, the lanes' tangents over their records
 * (tangent_step), a loop over the lanes that the compiler vectorizes (tests/test_native_build.py checks gcc's
 * report on the TPASS_VARIANT lines for AVX2 and AVX-512); all lanes, parked ones included (branch-free, as
 * the forward step's lane loops). The loop over the directions is outside it, scalar. */
#define TPASS_VARIANT(NAME, AERO, SPLINE)                                                                         \
    __attribute__((noinline)) static void NAME(const Block *restrict B, TLanes *restrict t, const real *restrict ctab, \
                                               const real *restrict rec, const int32_t (*restrict cnz)[LANES],       \
                                               const int nd, const int ts, const int A) {                            \
        for (int d = 0; d < nd; d++) {                                                                             \
            int curve = 0;                                                                                         \
            for (int j = 0; j < LANES; j++) curve |= cnz[d][j];                                                    \
            if (curve)                                                                                             \
                for (int j = 0; j < LANES; j++) tangent_step(B, t, ctab, rec, j, d, ts, A, AERO, SPLINE, 1);       \
            else                                                                                                   \
                for (int j = 0; j < LANES; j++) tangent_step(B, t, ctab, rec, j, d, ts, A, AERO, SPLINE, 0);       \
        }                                                                                                          \
    }
TPASS_VARIANT(tpass_vacuum, 0, 0)
TPASS_VARIANT(tpass_lin, 1, 0)
TPASS_VARIANT(tpass_spl, 1, 1)
#undef TPASS_VARIANT

/* The recording pass of a step: record_lane over the lanes, a vector loop. Its own function, so that the
 * record is a restrict parameter known not to be NULL (advance_lane's ``rec ? rec + k : NULL`` then folds to
 * one base plus constant offsets): as a restrict local of the step (issue 23's first version) gcc wanted
 * hundreds of run-time alias checks and, with lookup_rec's two-int pointer arithmetic, no gather either, and
 * kept this loop scalar (the pass cost about 8 forward steps per step, Zen 3). tests/test_native_build.py
 * checks the RPASS_VARIANT lines. */
#define RPASS_VARIANT(NAME, AERO, GRID, SPLINE)                                                                   \
    __attribute__((noinline)) static void NAME(const Ctx *restrict C, const Block *restrict B, real *restrict rec, \
                                               const real *restrict tab, const real *restrict grid,                \
                                               const real *restrict gpad, const int32_t *restrict cbase) {         \
        if (!rec) __builtin_unreachable(); /* so that ``rec ? rec + k : NULL`` in advance_lane folds */           \
        Tab T = tab_view(C, B);                                                                                   \
        T.tab = tab, T.grid = grid, T.gpad = gpad, T.cbase = cbase;                                               \
        for (int j = 0; j < LANES; j++) record_lane(C, B, T, j, rec, AERO, GRID, SPLINE);                         \
    }
RPASS_VARIANT(rpass_vacuum, 0, GRID_UNIFORM, 0)
RPASS_VARIANT(rpass_u_lin, 1, GRID_UNIFORM, 0)
RPASS_VARIANT(rpass_u_spl, 1, GRID_UNIFORM, 1)
RPASS_VARIANT(rpass_n_lin, 1, GRID_CELLS, 0)
RPASS_VARIANT(rpass_n_spl, 1, GRID_CELLS, 1)
RPASS_VARIANT(rpass_scan_lin, 1, GRID_SCAN, 0)
RPASS_VARIANT(rpass_scan_spl, 1, GRID_SCAN, 1)
#undef RPASS_VARIANT

/* The tangent step variants (no hysteresis): the recording pass (RPASS), the forward step itself (step_lane,
 * as STEP_VARIANT takes it), the zmin record, then the tangent pass (TPASS). */
#define TSTEP_VARIANT(NAME, AERO, GRID, SPLINE, RPASS, TPASS)                                                     \
    static void NAME(const Ctx *restrict C, Block *restrict B, TBlock *restrict TB, const real *restrict tab,     \
                     const real *restrict grid, const real *restrict gpad, const int32_t *restrict cbase,         \
                     const int nd) {                                                                              \
        real *restrict rec = (real *)__builtin_assume_aligned(TB->rec, 64);                                       \
        Tab T = tab_view(C, B);                                                                                   \
        T.tab = tab, T.grid = grid, T.gpad = gpad, T.cbase = cbase;                                               \
        RPASS(C, B, rec, tab, grid, gpad, cbase);                                                                 \
        memcpy(TB->zmin0, B->zmin, sizeof B->zmin);                                                               \
        memcpy(B->s0.px, B->s.px, sizeof B->s.px), memcpy(B->s0.py, B->s.py, sizeof B->s.py);                     \
        memcpy(B->s0.pz, B->s.pz, sizeof B->s.pz), memcpy(B->s0.vx, B->s.vx, sizeof B->s.vx);                     \
        memcpy(B->s0.vy, B->s.vy, sizeof B->s.vy), memcpy(B->s0.vz, B->s.vz, sizeof B->s.vz);                     \
        for (int j = 0; j < LANES; j++) step_lane(C, B, T, j, AERO, GRID, SPLINE, 0);                             \
        for (int j = 0; j < LANES; j++) record_zmin(B, TB->zmin0, j, rec);                                        \
        TPASS(B, &TB->t, TB->ctab, rec, (const int32_t (*)[LANES])TB->cnz, nd, C->ts, C->A);                      \
    }
/* the seven tangent step variants (tests/test_native_build.py checks that the lane loops of the first five
 * vectorize, their recording and tangent passes included; the scan ones loop over the nodes, scalar as their
 * forward steps) */
TSTEP_VARIANT(tstep_vacuum, 0, GRID_UNIFORM, 0, rpass_vacuum, tpass_vacuum)
TSTEP_VARIANT(tstep_u_lin, 1, GRID_UNIFORM, 0, rpass_u_lin, tpass_lin)
TSTEP_VARIANT(tstep_u_spl, 1, GRID_UNIFORM, 1, rpass_u_spl, tpass_spl)
TSTEP_VARIANT(tstep_n_lin, 1, GRID_CELLS, 0, rpass_n_lin, tpass_lin)
TSTEP_VARIANT(tstep_n_spl, 1, GRID_CELLS, 1, rpass_n_spl, tpass_spl)
TSTEP_VARIANT(tstep_scan_lin, 1, GRID_SCAN, 0, rpass_scan_lin, tpass_lin)
TSTEP_VARIANT(tstep_scan_spl, 1, GRID_SCAN, 1, rpass_scan_spl, tpass_spl)
#undef TSTEP_VARIANT

typedef void (*tstep_fn)(const Ctx *restrict, Block *restrict, TBlock *restrict, const real *restrict,
                         const real *restrict, const real *restrict, const int32_t *restrict, int);

static tstep_fn pick_tstep(const Ctx *C) {
    static const tstep_fn table[3][2] = {
        {tstep_n_lin, tstep_n_spl}, {tstep_u_lin, tstep_u_spl}, {tstep_scan_lin, tstep_scan_spl}};
    if (!C->aero) return tstep_vacuum;
    const int grid = C->uniform ? GRID_UNIFORM : (C->ncell > 0 ? GRID_CELLS : GRID_SCAN);
    return table[grid][C->spline ? 1 : 0];
}

/* Clear lane j's tangents (a parked lane: it computes along with zeros). */
static void tclear_lane(TLanes *t, int j) {
    real (*row)[LANES] = (real (*)[LANES])t;
    for (int k = 0; k < TROWS; k++) row[k][j] = 0;
}

/* load_lane and the tangents' seeds (zero past nd); the release derivative's tangent (the first k1). */
static void tload_lane(const TCtx *X, Block *B, TBlock *TB, int j, int64_t i) {
    const Ctx *C = &X->c;
    const int nd = X->nd, ts = C->ts;
    load_lane(C, B, j, i, i);
    TLanes *t = &TB->t;
    tclear_lane(t, j);
    const real *dy = X->dy0 + (size_t)i * 12 * nd, *dp = X->dprm + (size_t)i * NPRM * nd;
    for (int c = 0; c < 3; c++)
        for (int d = 0; d < nd; d++) {
            TT(p, c) = dy[(0 + c) * nd + d];
            TT(v, c) = dy[(3 + c) * nd + d];
            TT(H, c) = dy[(6 + c) * nd + d];
            TT(n, c) = dy[(9 + c) * nd + d];
        }
    const real im = B->inv_m[j], il = B->inv_il[j], half_w = (real)0.5 * B->w[j];
    for (int d = 0; d < nd; d++) {
        t->im[d][j] = -im * im * dp[P_MASS * nd + d];
        t->il[d][j] = -il * il * dp[P_IL * nd + d];
        t->w[d][j] = dp[P_W * nd + d];
        t->qs[d][j] = (real)0.5 * C->rho * (real)3.141592653589793 * half_w * dp[P_W * nd + d];
        t->zmin[d][j] = B->s.pz[j] < (real)0 ? TT(p, 2) : (real)0;
    }
    real *ctj = TB->ctab + (size_t)j * (size_t)ts * TDIR;
    const real *dc = X->dcurves + (size_t)i * (size_t)ts * nd;
    memset(ctj, 0, sizeof(real) * (size_t)ts * TDIR);
    for (int d = 0; d < TDIR; d++) TB->cnz[d][j] = 0;
    for (int k = 0; k < ts; k++)
        for (int d = 0; d < nd; d++) {
            ctj[(size_t)k * TDIR + d] = dc[(size_t)k * nd + d];
            TB->cnz[d][j] |= dc[(size_t)k * nd + d] != (real)0;
        }
    /* the release derivative, recorded in the end derivative's place (free between steps) */
    real *rec = TB->rec;
    const real *y = C->y0 + i * 12;
    int sep = 0;
    real dv[3], dh[3], dn[3], alpha;
    const Tab T = tab_view(C, B);
    deriv(C, B, T, j, y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], &sep, 1, dv, dh, dn, &alpha,
          rec + S_DER(3) * LANES, C->aero, C->uniform ? GRID_UNIFORM : GRID_SCAN, C->spline, 0);
    for (int d = 0; d < nd; d++) {
        const real v0[3] = {TT(v, 0), TT(v, 1), TT(v, 2)}, H0[3] = {TT(H, 0), TT(H, 1), TT(H, 2)};
        const real n0[3] = {TT(n, 0), TT(n, 1), TT(n, 2)};
        real kv[3], kh[3];
        deriv_t(B, t, TB->ctab, rec + S_DER(3) * LANES, j, d, ts, C->A, v0, H0, n0, kv, kh, NULL, C->aero, C->spline, 0,
                1);
        for (int c = 0; c < 3; c++) TT(k1v, c) = kv[c], TT(k1h, c) = kh[c];
    }
}

/* finish_lane and the outputs' tangents: x, y, t and max height (the contact's root implicit). */
static void tfinish_lane(const TCtx *X, const Block *B, const TBlock *TB, int j) {
    const Ctx *C = &X->c;
    finish_lane(C, B, j);
    const int nd = X->nd;
    const int64_t i = B->idx[j];
    const TLanes *t = &TB->t;
    const real h = B->h[j];
    const Lanes *S = &B->s, *S0 = &B->s0;
    real *o = X->dout + (size_t)i * 4 * nd;
    if (B->landed[j]) {
        const real z0 = S0->pz[j], z1 = S->pz[j], m0 = h * S0->vz[j], m1 = h * S->vz[j];
        const real s = hermite_root(z0, z1, m0, m1);
        const real s2 = s * s, s3 = s * s * s;
        const real b00 = 2 * s3 - 3 * s2 + 1, b10 = s3 - 2 * s2 + s, b01 = -2 * s3 + 3 * s2, b11 = s3 - s2;
        const real g00 = 6 * s2 - 6 * s, g10 = 3 * s2 - 4 * s + 1, g01 = -6 * s2 + 6 * s, g11 = 3 * s2 - 2 * s;
        real dz = g00 * z0 + g10 * m0 + g01 * z1 + g11 * m1;
        dz = FABS(dz) > (real)1e-12 ? dz : (real)1e-12;
        const real ins = (s > (real)0 && s < (real)1) ? (real)1 : (real)0;
        const real xs = g00 * S0->px[j] + g10 * (h * S0->vx[j]) + g01 * S->px[j] + g11 * (h * S->vx[j]);
        const real ys = g00 * S0->py[j] + g10 * (h * S0->vy[j]) + g01 * S->py[j] + g11 * (h * S->vy[j]);
        for (int d = 0; d < nd; d++) {
            const real zt = b00 * TT(p0, 2) + b10 * h * TT(v0, 2) + b01 * TT(p, 2) + b11 * h * TT(v, 2);
            const real dsd = -ins * zt / dz;
            o[0 * nd + d] = b00 * TT(p0, 0) + b10 * h * TT(v0, 0) + b01 * TT(p, 0) + b11 * h * TT(v, 0) + xs * dsd;
            o[1 * nd + d] = b00 * TT(p0, 1) + b10 * h * TT(v0, 1) + b01 * TT(p, 1) + b11 * h * TT(v, 1) + ys * dsd;
            o[2 * nd + d] = h * dsd;
        }
    } else {
        for (int d = 0; d < nd; d++) {
            o[0 * nd + d] = TT(p, 0);
            o[1 * nd + d] = TT(p, 1);
            o[2 * nd + d] = 0;
        }
    }
    for (int d = 0; d < nd; d++) o[3 * nd + d] = -t->zmin[d][j];
}

static void *tworker(void *arg) {
    TCtx *X = (TCtx *)arg;
    Ctx *C = &X->c;
    const size_t ct_bytes = (sizeof(real) * (size_t)LANES * (size_t)C->ts * TDIR + 63) / 64 * 64;
    const size_t rec_bytes = (sizeof(real) * (size_t)NREC * LANES + 63) / 64 * 64;
    Block *B = (Block *)aligned_alloc(64, (sizeof(Block) + 63) / 64 * 64);
    TBlock *TB = (TBlock *)aligned_alloc(64, (sizeof(TBlock) + 63) / 64 * 64);
    real *tab = (real *)malloc(sizeof(real) * (size_t)LANES * (size_t)C->ts);
    real *ctab = (real *)aligned_alloc(64, ct_bytes);
    real *rec = (real *)aligned_alloc(64, rec_bytes);
    if (!B || !TB || !tab || !ctab || !rec) {
        free(B), free(TB), free(tab), free(ctab), free(rec);
        return (void *)1;
    }
    memset(rec, 0, rec_bytes);
    memset(ctab, 0, ct_bytes);
    memset(&TB->t, 0, sizeof TB->t);
    memset(TB->cnz, 0, sizeof TB->cnz);
    B->tab = tab, TB->ctab = ctab, TB->rec = rec;
    int active = 0;
    for (int j = 0; j < LANES; j++) {
        int64_t i = take(C);
        if (i < C->n) {
            tload_lane(X, B, TB, j, i);
            active++;
        } else {
            park_lane(C, B, j);
        }
    }
    const tstep_fn step = pick_tstep(C);
    while (active > 0) {
        step(C, B, TB, B->tab, C->grid, C->gpad, C->cbase, X->nd);
        for (int j = 0; j < LANES; j++) {
            if (B->idx[j] < 0 || !(B->landed[j] || B->step[j] >= B->maxs[j])) continue;
            tfinish_lane(X, B, TB, j);
            int64_t i = take(C);
            if (i < C->n) {
                tload_lane(X, B, TB, j, i);
            } else {
                park_lane(C, B, j);
                tclear_lane(&TB->t, j);
                for (int d = 0; d < TDIR; d++) TB->cnz[d][j] = 0;
                active--;
            }
        }
    }
    free(tab), free(ctab), free(rec), free(TB), free(B);
    return NULL;
}

/* Simulate n throws with the tangents of nd <= TDIR directions (see the section's comment).
 * Returns 0 on success, 3 with hysteresis (not covered), 4 for nd outside [1, TDIR]. */
int SUFFIX(discus_tangents)(int64_t n, int threads, const real *y0, const real *prm, const int32_t *maxs,
                            const real *curves, const real *grid, int A, int uniform, int aero, int hyst, int spline,
                            real rho, real g, real wx, real wy, real wz, int nd, const real *dy0, const real *dprm,
                            const real *dcurves, real *out, int32_t *steps, real *dout) {
    if (n <= 0) return 0;
    if (A < 2) return 2;
    if (hyst && aero) return 3;
    if (nd < 1 || nd > TDIR) return 4;
    TCtx X;
    Ctx *C = &X.c;
    C->n = n, C->y0 = y0, C->prm = prm, C->maxs = maxs, C->curves = curves, C->grid = grid;
    C->A = A, C->uniform = uniform, C->aero = aero, C->hyst = 0, C->spline = spline;
    C->nv = spline ? 2 : 1;
    C->ts = C->nv * A * 3;
    C->rho = rho, C->g = g, C->wx = wx, C->wy = wy, C->wz = wz;
    C->out = out, C->steps = steps, C->next = 0;
    C->gpad = grid, C->cbase = NULL, C->cscale = 0, C->ncell = 0;
    X.nd = nd, X.dy0 = dy0, X.dprm = dprm, X.dcurves = dcurves, X.dout = dout;
    real *gpad = NULL;
    int32_t *cbase = NULL;
    if (aero && !uniform && grid_index(C, &gpad, &cbase) != 0) {
        free(gpad);
        free(cbase);
        return 1;
    }
    if (threads < 1) threads = 1;
    int64_t per = (n + LANES - 1) / LANES;
    if (threads > per) threads = (int)per;
    pthread_t tid[256];
    if (threads > 256) threads = 256;
    int started = 0, rc = 0;
    for (int k = 1; k < threads; k++) {
        if (pthread_create(&tid[k], NULL, tworker, &X) != 0) break;
        started++;
    }
    if (tworker(&X) != NULL) rc = 1;
    for (int k = 1; k <= started; k++) {
        void *r = NULL;
        pthread_join(tid[k], &r);
        if (r != NULL) rc = 1;
    }
    free(gpad);
    free(cbase);
    return rc;
}

/* The most tangent directions one call carries. */
int SUFFIX(discus_tangent_dirs)(void) { return TDIR; }
#undef RR
#undef TT
