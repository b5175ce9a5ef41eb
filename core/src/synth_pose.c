/*
 * synth_pose.c — natural random hand poses within the DOF table's limits
 * (open, spread, fist, pinch, pointing, relaxed half-curl, thumbs-up; the
 * fingers' joints correlated: DIP ~ 2/3 PIP, MCP ~ PIP) and random
 * viewpoints around the hand.
 */
#include "synth.h"

#include "model.h"

#include <stdio.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

static void set_dof(const hs_model *m, double *theta, const char *name, double v) {
    for (int d = 0; d < m->ndof; d++)
        if (!strcmp(m->dofs[d].name, name)) {
            if (v < m->dofs[d].lower) v = m->dofs[d].lower;
            if (v > m->dofs[d].upper) v = m->dofs[d].upper;
            theta[d] = v;
            return;
        }
}

static const char *const finger_name[4] = {"index-finger", "middle-finger", "ring-finger", "pinky-finger"};

/* curl c in about [-0.15, 1]: 0 straight, 1 a tight fist */
static void finger(const hs_model *m, hs__rng *r, double *theta, int f, double c, double spread) {
    char n[96];
    double jit = 4 * DEG;
    double mcp = c * 85 * DEG + hs__rng_range(r, -jit, jit);
    double pip = (c > 0 ? c * 100 * DEG : 0.0) + hs__rng_range(r, -jit, jit);
    double dip = 2.0 / 3.0 * pip + hs__rng_range(r, -jit, jit);
    snprintf(n, sizeof n, "%s-phalanx-proximal.flex", finger_name[f]); set_dof(m, theta, n, mcp);
    snprintf(n, sizeof n, "%s-phalanx-intermediate.flex", finger_name[f]); set_dof(m, theta, n, pip);
    snprintf(n, sizeof n, "%s-phalanx-distal.flex", finger_name[f]); set_dof(m, theta, n, dip);
    /* spread fans the fingers about the middle; it closes as they curl */
    static const double fan[4] = {1.0, 0.15, -0.8, -1.3};
    double ab = spread * fan[f] * 18 * DEG * (1 - 0.7 * (c > 0 ? c : 0)) + hs__rng_range(r, -3 * DEG, 3 * DEG);
    snprintf(n, sizeof n, "%s-phalanx-proximal.abduct", finger_name[f]); set_dof(m, theta, n, ab);
    if (f >= 2) { /* palm cupping with the ring and pinky curl */
        snprintf(n, sizeof n, "%s-metacarpal.flex", finger_name[f]);
        set_dof(m, theta, n, (c > 0 ? c : 0) * (f == 2 ? 12 : 20) * DEG + hs__rng_range(r, -2 * DEG, 2 * DEG));
        snprintf(n, sizeof n, "%s-metacarpal.abduct", finger_name[f]);
        set_dof(m, theta, n, -spread * (f == 2 ? 3 : 6) * DEG);
    }
}

/* thumb: flex in [-0.3, 1] (1 across the palm), abduct in [-0.3, 1] */
static void thumb(const hs_model *m, hs__rng *r, double *theta, double flex, double abduct) {
    double jit = 4 * DEG;
    set_dof(m, theta, "thumb-metacarpal.flex", flex * 45 * DEG + hs__rng_range(r, -jit, jit));
    set_dof(m, theta, "thumb-metacarpal.abduct", abduct * 40 * DEG + hs__rng_range(r, -jit, jit));
    set_dof(m, theta, "thumb-metacarpal.twist", flex * 20 * DEG + hs__rng_range(r, -jit, jit));
    double mcp = flex * 55 * DEG + hs__rng_range(r, -jit, jit);
    set_dof(m, theta, "thumb-phalanx-proximal.flex", mcp);
    set_dof(m, theta, "thumb-phalanx-proximal.abduct", hs__rng_range(r, -5 * DEG, 5 * DEG));
    set_dof(m, theta, "thumb-phalanx-distal.flex", 0.9 * mcp + hs__rng_range(r, -jit, jit));
}

void hs__synth_pose_sample(const hs_model *m, hs__rng *r, double *theta, const char **kind) {
    for (int d = 0; d < m->ndof; d++) theta[d] = 0.0;
    static const char *const kinds[7] = {"open", "spread", "fist", "pinch", "pointing", "relaxed", "thumbs-up"};
    int k = (int)(hs__rng_uniform(r) * 7);
    if (k > 6) k = 6;
    *kind = kinds[k];
    double c[4], spread = 0, tf = 0, ta = 0;
    switch (k) {
    case 0: /* open */
        for (int f = 0; f < 4; f++) c[f] = hs__rng_range(r, -0.05, 0.18);
        spread = hs__rng_range(r, 0.0, 0.4); tf = hs__rng_range(r, -0.2, 0.2); ta = hs__rng_range(r, 0.2, 0.6);
        break;
    case 1: /* spread */
        for (int f = 0; f < 4; f++) c[f] = hs__rng_range(r, -0.15, 0.08);
        spread = hs__rng_range(r, 0.6, 1.0); tf = hs__rng_range(r, -0.3, 0.0); ta = hs__rng_range(r, 0.6, 1.0);
        break;
    case 2: /* fist */
        for (int f = 0; f < 4; f++) c[f] = hs__rng_range(r, 0.85, 1.0);
        spread = hs__rng_range(r, -0.2, 0.1); tf = hs__rng_range(r, 0.6, 1.0); ta = hs__rng_range(r, -0.2, 0.2);
        break;
    case 3: /* pinch */
        c[0] = hs__rng_range(r, 0.40, 0.62);
        for (int f = 1; f < 4; f++) c[f] = hs__rng_range(r, 0.05, 0.85);
        spread = hs__rng_range(r, 0.0, 0.4); tf = hs__rng_range(r, 0.45, 0.75); ta = hs__rng_range(r, 0.3, 0.7);
        break;
    case 4: /* pointing */
        c[0] = hs__rng_range(r, -0.05, 0.12);
        for (int f = 1; f < 4; f++) c[f] = hs__rng_range(r, 0.8, 1.0);
        spread = hs__rng_range(r, 0.0, 0.3); tf = hs__rng_range(r, 0.5, 0.9); ta = hs__rng_range(r, 0.0, 0.4);
        break;
    case 5: { /* relaxed half-curl, more towards the pinky */
        double b = hs__rng_range(r, 0.2, 0.45);
        for (int f = 0; f < 4; f++) c[f] = b + 0.06 * f + hs__rng_range(r, -0.06, 0.06);
        spread = hs__rng_range(r, 0.0, 0.3); tf = hs__rng_range(r, 0.1, 0.4); ta = hs__rng_range(r, 0.2, 0.5);
        break;
    }
    default: /* thumbs-up */
        for (int f = 0; f < 4; f++) c[f] = hs__rng_range(r, 0.85, 1.0);
        spread = 0; tf = hs__rng_range(r, -0.3, -0.1); ta = hs__rng_range(r, 0.5, 1.0);
        break;
    }
    for (int f = 0; f < 4; f++) finger(m, r, theta, f, c[f], spread);
    thumb(m, r, theta, tf, ta);
}

/* rotation vector of a rotation matrix (row-major) */
static void matrix_to_rotvec(const double *R, double *w) {
    double tr = R[0] + R[4] + R[8];
    double c = 0.5 * (tr - 1);
    c = c > 1 ? 1 : (c < -1 ? -1 : c);
    double th = acos(c);
    double v[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};
    if (th < 1e-9) { w[0] = 0.5 * v[0]; w[1] = 0.5 * v[1]; w[2] = 0.5 * v[2]; return; }
    if (th > 3.14159265358979323846 - 1e-6) {
        /* axis from the largest diagonal entry of (R + I) / 2 */
        int i = R[0] > R[4] ? (R[0] > R[8] ? 0 : 2) : (R[4] > R[8] ? 1 : 2);
        double a[3];
        a[i] = sqrt(fmax(0, 0.5 * (R[4 * i] + 1)));
        for (int j = 0; j < 3; j++)
            if (j != i) a[j] = 0.5 * (R[3 * i + j] + R[3 * j + i]) / (2 * a[i]);
        double n = hs__v3_norm(a);
        for (int j = 0; j < 3; j++) w[j] = a[j] / n * th;
        return;
    }
    double s = th / (2 * sin(th));
    for (int j = 0; j < 3; j++) w[j] = v[j] * s;
}

void hs__synth_view_sample(hs__rng *r, double centre, double spread, double *rotvec) {
    /* direction from the hand to the camera, in the model frame: an
     * azimuth about the finger axis (palm, back, sides; any with spread
     * 2 pi), elevation from -25 (towards the forearm, which would hide the
     * hand) to +50 degrees */
    const double two_pi = 2 * 3.14159265358979323846;
    double u = hs__rng_uniform(r);
    /* (any azimuth drawn as before the spread existed: the same data, byte for byte) */
    double az = spread >= two_pi ? u * two_pi : centre + (u - 0.5) * spread;
    double el = hs__rng_range(r, -25 * DEG, 50 * DEG);
    double v[3] = {cos(el) * sin(az), sin(el), cos(el) * cos(az)};
    double zc[3] = {-v[0], -v[1], -v[2]};
    /* image "up" near the fingers' direction, rolled by up to 100 degrees */
    double Y[3] = {0, 1, 0};
    double dp = hs__v3_dot(Y, zc);
    double up[3] = {Y[0] - dp * zc[0], Y[1] - dp * zc[1], Y[2] - dp * zc[2]};
    double n = hs__v3_norm(up);
    for (int c = 0; c < 3; c++) up[c] /= n;
    double side[3];
    hs__v3_cross(zc, up, side); /* zc x up */
    double roll = hs__rng_range(r, -100 * DEG, 100 * DEG);
    double yc[3], xc[3];
    for (int c = 0; c < 3; c++) yc[c] = -(cos(roll) * up[c] + sin(roll) * side[c]);
    hs__v3_cross(yc, zc, xc);
    double R[9] = {xc[0], xc[1], xc[2], yc[0], yc[1], yc[2], zc[0], zc[1], zc[2]};
    matrix_to_rotvec(R, rotvec);
}
