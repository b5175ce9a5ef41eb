/*
 * template_shape.c — the designed hand as a smooth union of round cones and
 * ellipsoids around a rounded palm box and a forearm stub (template_shape.h).
 * Every number below is a design choice in millimetres for an adult right
 * hand of length 185 mm and palm breadth 85 mm.
 */
#include "template_shape.h"

#include "skeleton.h"

#include <string.h>

#define TIP_DEPTH 2.5 /* mm under the fingertip surface */

static void normalize3(double *v) {
    double n = hs__v3_norm(v);
    if (n > 0) { v[0] /= n; v[1] /= n; v[2] /= n; }
}
static double clampd(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }
static double maxd(double a, double b) { return a > b ? a : b; }
static double mind(double a, double b) { return a < b ? a : b; }

static double seg_distance(const double *p, const double *a, const double *b) {
    double ab[3], ap[3];
    hs__v3_sub(b, a, ab);
    hs__v3_sub(p, a, ap);
    double l2 = hs__v3_dot(ab, ab);
    double t = l2 > 0 ? clampd(hs__v3_dot(ap, ab) / l2, 0.0, 1.0) : 0.0;
    double d[3] = {ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2]};
    return hs__v3_norm(d);
}

/* polynomial smooth minimum, blend radius k */
static double smin(double a, double b, double k) {
    if (k <= 0) return mind(a, b);
    double h = maxd(k - fabs(a - b), 0.0) / k;
    return mind(a, b) - h * h * k * 0.25;
}

/* frame from an axis and a dorsal hint */
static void make_frame(hs__shape_prim *p, const double axis[3], const double dor_hint[3]) {
    memcpy(p->axis, axis, sizeof p->axis);
    normalize3(p->axis);
    double d[3];
    double t = hs__v3_dot(dor_hint, p->axis);
    for (int k = 0; k < 3; k++) d[k] = dor_hint[k] - t * p->axis[k];
    normalize3(d);
    memcpy(p->dor, d, sizeof d);
    hs__v3_cross(p->axis, p->dor, p->lat);
}

static hs__shape_prim *add_prim(hs__hand_shape *s) {
    hs__shape_prim *p = &s->prim[s->nprim++];
    memset(p, 0, sizeof *p);
    p->flat = 1.0;
    return p;
}

static void add_cone(hs__hand_shape *s, const double a[3], const double b[3], double r0, double r1,
                     double flat, const double dor_hint[3]) {
    hs__shape_prim *p = add_prim(s);
    double ax[3];
    hs__v3_sub(b, a, ax);
    p->kind = 0;
    memcpy(p->a, a, sizeof p->a);
    p->len = hs__v3_norm(ax);
    make_frame(p, ax, dor_hint);
    p->r0 = r0;
    p->r1 = r1;
    p->flat = flat;
    for (int k = 0; k < 3; k++) p->bc[k] = 0.5 * (a[k] + b[k]);
    p->br = 0.5 * p->len + maxd(r0, r1);
}

static void add_ellipsoid(hs__hand_shape *s, const double c[3], const double axis[3],
                          const double dor_hint[3], double ra, double rl, double rd) {
    hs__shape_prim *p = add_prim(s);
    p->kind = 1;
    memcpy(p->a, c, sizeof p->a);
    make_frame(p, axis, dor_hint);
    p->rad[0] = ra; p->rad[1] = rl; p->rad[2] = rd;
    memcpy(p->bc, c, sizeof p->bc);
    p->br = maxd(ra, maxd(rl, rd));
}

static double prim_eval(const hs__shape_prim *p, const double x[3]) {
    double d[3];
    hs__v3_sub(x, p->a, d);
    double u = hs__v3_dot(d, p->axis), l = hs__v3_dot(d, p->lat), t = hs__v3_dot(d, p->dor);
    if (p->kind == 0) {
        t /= p->flat;
        double h = p->len, b = (p->r0 - p->r1) / h, a = sqrt(1.0 - b * b);
        double qx = sqrt(l * l + t * t), qy = u;
        double k = -b * qx + a * qy;
        double v;
        if (k < 0) v = sqrt(qx * qx + qy * qy) - p->r0;
        else if (k > a * h) v = sqrt(qx * qx + (qy - h) * (qy - h)) - p->r1;
        else v = qx * a + qy * b - p->r0;
        return v * (0.5 * (1.0 + p->flat)); /* rough distance rescale */
    }
    double q0 = u / p->rad[0], q1 = l / p->rad[1], q2 = t / p->rad[2];
    double k0 = sqrt(q0 * q0 + q1 * q1 + q2 * q2);
    double w0 = q0 / p->rad[0], w1 = q1 / p->rad[1], w2 = q2 / p->rad[2];
    double k1 = sqrt(w0 * w0 + w1 * w1 + w2 * w2);
    if (k1 < 1e-12) return -mind(p->rad[0], mind(p->rad[1], p->rad[2]));
    return k0 * (k0 - 1.0) / k1;
}

/* distal edge of the palm box: an arch through the knuckles */
static double palm_top(double x) {
    double dx = x + 10.5;
    return 104.0 - 0.0075 * dx * dx;
}
static double palm_halfwidth(double y) {
    double t = clampd((y - 8.0) / 50.0, 0.0, 1.0);
    t = t * t * (3 - 2 * t);
    return 31.0 + t * (40.1 - 31.0);
}

double hs__hand_shape_palm(const hs__hand_shape *s, const double p[3]) {
    /* rounded palm box */
    double r = s->palm_r;
    double dx = fabs(p[0] - s->palm_cx) - palm_halfwidth(p[1]) + r;
    double dy = maxd(s->palm_y0 - p[1], p[1] - palm_top(p[0])) + r;
    double dz = fabs(p[2] - s->palm_cz) - s->palm_hz + r;
    double ox = maxd(dx, 0), oy = maxd(dy, 0), oz = maxd(dz, 0);
    double palm = sqrt(ox * ox + oy * oy + oz * oz) + mind(maxd(dx, maxd(dy, dz)), 0.0) - r;
    /* forearm stub: elliptic cylinder along y, capped at fore_y1 */
    double ex = p[0] / s->fore_rx, ez = (p[2] - s->fore_cz) / s->fore_rz;
    double k0 = sqrt(ex * ex + ez * ez);
    double wx = ex / s->fore_rx, wz = ez / s->fore_rz;
    double k1 = sqrt(wx * wx + wz * wz);
    double e2 = k1 > 1e-12 ? k0 * (k0 - 1.0) / k1 : -s->fore_rz;
    double fore = maxd(e2, p[1] - s->fore_y1);
    return smin(palm, fore, s->fore_k);
}

double hs__hand_shape_eval(const hs__hand_shape *s, const double p[3]) {
    double f = hs__hand_shape_palm(s, p);
    for (int g = 0; g < s->ngroup; g++) {
        const hs__shape_group *G = &s->group[g];
        double bound = seg_distance(p, G->ba, G->bb) - G->br;
        if (bound >= f + G->k) continue; /* cannot change the smooth union */
        double v = INFINITY;
        for (int i = G->first; i < G->first + G->count; i++) {
            const hs__shape_prim *P = &s->prim[i];
            double e[3];
            hs__v3_sub(p, P->bc, e);
            double pb = hs__v3_norm(e) - P->br;
            if (pb >= v + G->k_inner) continue;
            double pv = prim_eval(P, p);
            v = (v == INFINITY) ? pv : smin(v, pv, G->k_inner);
        }
        if (v != INFINITY) f = smin(f, v, G->k);
    }
    return f;
}

double hs__hand_shape_grad(const hs__hand_shape *s, const double p[3], double g[3]) {
    const double h = 1e-5;
    double f = hs__hand_shape_eval(s, p);
    for (int k = 0; k < 3; k++) {
        double a[3] = {p[0], p[1], p[2]};
        a[k] += h;
        g[k] = (hs__hand_shape_eval(s, a) - f) / h;
    }
    return f;
}

static void begin_group(hs__hand_shape *s, double k_inner, double k) {
    hs__shape_group *G = &s->group[s->ngroup];
    G->first = s->nprim;
    G->count = 0;
    G->k_inner = k_inner;
    G->k = k;
}
static void end_group(hs__hand_shape *s) {
    hs__shape_group *G = &s->group[s->ngroup++];
    G->count = s->nprim - G->first;
    /* bounding capsule: the segment between the two primitive centres that
     * are farthest apart, radius covering every primitive's sphere */
    int ia = G->first, ib = G->first;
    double best = -1;
    for (int i = G->first; i < G->first + G->count; i++)
        for (int j = i; j < G->first + G->count; j++) {
            double d[3];
            hs__v3_sub(s->prim[i].bc, s->prim[j].bc, d);
            double l = hs__v3_norm(d);
            if (l > best) { best = l; ia = i; ib = j; }
        }
    memcpy(G->ba, s->prim[ia].bc, sizeof G->ba);
    memcpy(G->bb, s->prim[ib].bc, sizeof G->bb);
    double br = 0;
    for (int i = G->first; i < G->first + G->count; i++)
        br = maxd(br, seg_distance(s->prim[i].bc, G->ba, G->bb) + s->prim[i].br);
    G->br = br + G->k_inner;
}

static void point_along(const double a[3], const double dir[3], double len, double *out) {
    for (int k = 0; k < 3; k++) out[k] = a[k] + len * dir[k];
}

void hs__hand_shape_init(hs__hand_shape *s) {
    memset(s, 0, sizeof *s);
    s->y_cut = -20.0;
    s->palm_cx = -1.2;
    s->palm_cz = -3.0;
    s->palm_hz = 12.5;
    s->palm_r = 9.5;
    s->palm_y0 = 2.0;
    s->fore_rx = 27.0;
    s->fore_rz = 18.0;
    s->fore_cz = -2.5;
    s->fore_y1 = 8.0;
    s->fore_k = 20.0;
    s->box_lo[0] = -104; s->box_lo[1] = s->y_cut; s->box_lo[2] = -42;
    s->box_hi[0] = 56;   s->box_hi[1] = 194;      s->box_hi[2] = 26;

    const double up[3] = {0, 0, 1};
    double *J = s->joints;
    memset(J, 0, sizeof s->joints);

    /* ---- palm pads (one group: sharp among themselves, blended into the palm) */
    begin_group(s, 0.0, 10.0);
    {
        double c[3] = {-27.0, 39.0, -12.5}, ax[3] = {-0.62, 0.78, -0.1};
        add_ellipsoid(s, c, ax, up, 30.0, 16.5, 11.0); /* thenar */
    }
    {
        double c[3] = {29.0, 38.0, -9.5}, ax[3] = {0.12, 1.0, 0.0};
        add_ellipsoid(s, c, ax, up, 31.0, 11.0, 9.0); /* hypothenar */
    }
    {
        double c[3] = {-4.0, 84.0, -11.5}, ax[3] = {1.0, -0.12, 0.0};
        add_ellipsoid(s, c, ax, up, 35.0, 10.0, 6.0); /* distal palmar pad under the knuckles */
    }
    end_group(s);

    /* ---- fingers */
    struct finger {
        double cmc[3], mcp[3];
        double len[3];  /* MCP-PIP, PIP-DIP, DIP-tip surface */
        double rad[4];  /* at MCP, PIP, DIP, end of tip */
        double spread;  /* degrees, + towards +X (ulnar) */
    } fingers[4] = {
        {{-15.0, 22.0, -1.0}, {-32.0, 89.0, 0.0}, {39.5, 24.0, 23.0}, {9.6, 8.5, 7.5, 6.8}, -6.0},
        {{-4.0, 23.0, -1.0}, {-10.5, 92.0, 0.0}, {43.5, 26.5, 23.0}, {9.8, 8.8, 7.8, 7.0}, -0.5},
        {{7.0, 22.0, -1.0}, {10.0, 88.0, 0.0}, {40.5, 26.0, 23.0}, {9.3, 8.3, 7.4, 6.7}, 5.0},
        {{16.0, 20.0, -1.0}, {29.5, 79.0, 0.0}, {31.5, 19.5, 21.0}, {8.3, 7.4, 6.7, 6.1}, 10.0},
    };
    const double flat = 0.84;
    for (int fi = 0; fi < 4; fi++) {
        const struct finger *F = &fingers[fi];
        double ang = F->spread * 3.14159265358979323846 / 180.0;
        double dir[3] = {sin(ang), cos(ang), 0.0};
        double pip[3], dip[3], end[3], tip[3];
        point_along(F->mcp, dir, F->len[0], pip);
        point_along(pip, dir, F->len[1], dip);
        point_along(dip, dir, F->len[2] - F->rad[3], end);
        point_along(dip, dir, F->len[2] - 2.6, tip);
        int j0 = 5 + 5 * fi;
        memcpy(J + 3 * j0, F->cmc, 3 * sizeof(double));
        memcpy(J + 3 * (j0 + 1), F->mcp, 3 * sizeof(double));
        memcpy(J + 3 * (j0 + 2), pip, 3 * sizeof(double));
        memcpy(J + 3 * (j0 + 3), dip, 3 * sizeof(double));
        memcpy(J + 3 * (j0 + 4), tip, 3 * sizeof(double));

        begin_group(s, 2.5, 9.0);
        /* the finger starts a little inside the palm */
        double base[3];
        point_along(F->mcp, dir, -6.0, base);
        add_cone(s, base, pip, F->rad[0], F->rad[1], flat, up);
        add_cone(s, pip, dip, F->rad[1], F->rad[2], flat, up);
        add_cone(s, dip, end, F->rad[2], F->rad[3], flat, up);
        /* dorsal knuckle bumps at PIP and DIP */
        {
            double c[3];
            point_along(pip, up, 0.32 * F->rad[1], c);
            add_ellipsoid(s, c, dir, up, 0.72 * F->rad[1], 0.78 * F->rad[1], 0.72 * F->rad[1]);
            point_along(dip, up, 0.30 * F->rad[2], c);
            add_ellipsoid(s, c, dir, up, 0.65 * F->rad[2], 0.74 * F->rad[2], 0.70 * F->rad[2]);
        }
        /* fingertip pad (palmar side of the distal phalanx) */
        {
            double c[3], down[3] = {0, 0, -1};
            point_along(dip, dir, 0.52 * F->len[2], c);
            point_along(c, down, 0.22 * F->rad[3], c);
            add_ellipsoid(s, c, dir, up, 0.50 * F->len[2], 0.92 * F->rad[3], 0.72 * F->rad[3]);
        }
        end_group(s);
        /* metacarpal head (dorsal knuckle of the MCP joint), blended into the palm */
        begin_group(s, 0.0, 7.0);
        {
            double c[3] = {F->mcp[0], F->mcp[1] - 1.0, F->mcp[2] + 3.0};
            add_ellipsoid(s, c, dir, up, 9.0, 0.85 * F->rad[0], 7.0);
        }
        end_group(s);
    }

    /* ---- thumb: CMC near the wrist on the radial palmar side */
    {
        double cmc[3] = {-18.0, 19.0, -9.0};
        double a1 = 47.0, a2 = 42.0, a3 = 37.0;
        const double deg = 3.14159265358979323846 / 180.0;
        double d1[3] = {-sin(a1 * deg), cos(a1 * deg), -0.10};
        double d2[3] = {-sin(a2 * deg), cos(a2 * deg), -0.04};
        double d3[3] = {-sin(a3 * deg), cos(a3 * deg), 0.0};
        normalize3(d1); normalize3(d2); normalize3(d3);
        double mcp[3], ip[3], end[3], tip[3];
        const double L1 = 42.0, L2 = 30.0, L3 = 24.5, rt = 8.2;
        point_along(cmc, d1, L1, mcp);
        point_along(mcp, d2, L2, ip);
        point_along(ip, d3, L3 - rt, end);
        point_along(ip, d3, L3 - 2.6, tip);
        memcpy(J + 3 * 1, cmc, 3 * sizeof(double));
        memcpy(J + 3 * 2, mcp, 3 * sizeof(double));
        memcpy(J + 3 * 3, ip, 3 * sizeof(double));
        memcpy(J + 3 * 4, tip, 3 * sizeof(double));
        double tdor[3] = {-0.45, 0.0, 0.9}; /* thumbnail faces up and out */
        begin_group(s, 3.0, 11.0);
        add_cone(s, cmc, mcp, 13.0, 10.6, 0.86, tdor);
        add_cone(s, mcp, ip, 10.4, 9.5, 0.84, tdor);
        add_cone(s, ip, end, 9.5, rt, 0.82, tdor);
        {
            double c[3];
            point_along(mcp, tdor, 3.5, c);
            add_ellipsoid(s, c, d2, tdor, 7.5, 8.0, 7.5);
            point_along(ip, tdor, 2.8, c);
            add_ellipsoid(s, c, d3, tdor, 6.0, 7.4, 6.8);
            double pad[3], neg[3] = {-tdor[0], -tdor[1], -tdor[2]};
            point_along(ip, d3, 0.5 * L3, pad);
            point_along(pad, neg, 1.8, pad);
            add_ellipsoid(s, pad, d3, tdor, 0.5 * L3, 0.9 * rt, 0.74 * rt);
        }
        end_group(s);
    }
    /* tip joints: TIP_DEPTH under the designed fingertip surface, on the
     * distal phalanx axis (bisection on the implicit value) */
    for (int d = 0; d < 5; d++) {
        int jt = d == 0 ? 4 : 5 * d + 4, jd = jt - 1;
        double dir[3];
        hs__v3_sub(J + 3 * jt, J + 3 * jd, dir);
        normalize3(dir);
        double lo = 0.0, hi = 45.0;
        for (int it = 0; it < 60; it++) {
            double mid = 0.5 * (lo + hi), q[3];
            point_along(J + 3 * jd, dir, mid, q);
            if (hs__hand_shape_eval(s, q) < -TIP_DEPTH) lo = mid; else hi = mid;
        }
        point_along(J + 3 * jd, dir, lo, J + 3 * jt);
    }
    /* wrist joint: the origin */
}

void hs__template_skeleton(double *L, double *frames) {
    hs__hand_shape s;
    hs__hand_shape_init(&s);
    for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) L[i] = s.joints[i] * 1e-3;
    hs__compute_rest_frames(L, frames);
}
