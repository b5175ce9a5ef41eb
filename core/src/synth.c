/*
 * synth.c — hs_synth_dataset: the public entry of the synthetic
 * population (the pieces are in synth_subject.c, synth_pose.c,
 * synth_render.c, synth_write.c; the ground-truth format is in synth.h).
 * Also the deterministic random numbers every piece uses.
 */
#define _POSIX_C_SOURCE 200809L
#include "synth.h"

#include "model.h"
#include "pose.h"
#include "skeleton.h"

#include <errno.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* ---- random numbers: splitmix64 seeding, xoshiro256** ---------------------- */

static uint64_t splitmix(uint64_t *x) {
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void hs__rng_seed(hs__rng *r, uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
    uint64_t x = a;
    uint64_t h = splitmix(&x);
    x = h ^ b; h = splitmix(&x);
    x = h ^ c; h = splitmix(&x);
    x = h ^ d;
    for (int i = 0; i < 4; i++) r->s[i] = splitmix(&x);
}

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t hs__rng_next(hs__rng *r) {
    uint64_t *s = r->s;
    uint64_t res = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return res;
}

double hs__rng_uniform(hs__rng *r) { return (double)(hs__rng_next(r) >> 11) * (1.0 / 9007199254740992.0); }
double hs__rng_range(hs__rng *r, double lo, double hi) { return lo + (hi - lo) * hs__rng_uniform(r); }
double hs__rng_normal(hs__rng *r) {
    double u = 1.0 - hs__rng_uniform(r), v = hs__rng_uniform(r);
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586477 * v);
}

/* ---- helpers ------------------------------------------------------------------ */

static json_t *jarr(const double *v, size_t n) {
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++) json_array_append_new(a, json_real(v[i]));
    return a;
}

static json_t *jjoints(const double *xyz) {
    json_t *o = json_object();
    for (int j = 0; j < HS_NUM_JOINTS; j++) json_object_set_new(o, hs__joint_names[j], jarr(xyz + 3 * j, 3));
    return o;
}

static hs_status make_dir(const char *path) {
    if (mkdir(path, 0777) == 0) return HS_OK;
    int err = errno;
    struct stat sb;
    if (err == EEXIST && stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) return HS_OK;
    return hs__error(HS_ERR_IO, "hs_synth_dataset: cannot create folder '%s': %s", path, strerror(err));
}

static hs_status check_opt(const hs_synth_options *in, hs_synth_options *o) {
    const char *fn = "hs_synth_dataset";
    memset(o, 0, sizeof *o);
    if (in) {
        if (in->size < sizeof *in)
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: opt->size is %u, must be sizeof(hs_synth_options) = %zu",
                             fn, in->size, sizeof *in);
        *o = *in;
    }
    o->size = sizeof *o;
#define RANGE(cond, ...) do { if (!(cond)) return hs__error(HS_ERR_OUT_OF_RANGE, __VA_ARGS__); } while (0)
    if (o->seed == 0) o->seed = 1;
    if (o->subjects == 0) o->subjects = 20;
    RANGE(o->subjects >= 1 && o->subjects <= 10000, "%s: subjects is %d (must be 1..10000)", fn, o->subjects);
    if (o->frames_per_subject == 0) o->frames_per_subject = 5;
    RANGE(o->frames_per_subject >= 1 && o->frames_per_subject <= 1000,
          "%s: frames_per_subject is %d (must be 1..1000)", fn, o->frames_per_subject);
    if (o->width == 0) o->width = 640;
    if (o->height == 0) o->height = 480;
    RANGE(o->width >= 16 && o->width <= 8192, "%s: width is %d (must be 16..8192)", fn, o->width);
    RANGE(o->height >= 16 && o->height <= 8192, "%s: height is %d (must be 16..8192)", fn, o->height);
    if (o->fx == 0) o->fx = 475;
    if (o->fy == 0) o->fy = 475;
    RANGE(isfinite(o->fx) && o->fx > 0 && o->fx < 1e5, "%s: fx is %g (must be > 0)", fn, o->fx);
    RANGE(isfinite(o->fy) && o->fy > 0 && o->fy < 1e5, "%s: fy is %g (must be > 0)", fn, o->fy);
    if (o->cx == 0) o->cx = 0.5 * (o->width - 1);
    if (o->cy == 0) o->cy = 0.5 * (o->height - 1);
    RANGE(isfinite(o->cx) && o->cx >= 0 && o->cx <= o->width - 1, "%s: cx is %g (must be in [0, width-1])", fn, o->cx);
    RANGE(isfinite(o->cy) && o->cy >= 0 && o->cy <= o->height - 1, "%s: cy is %g (must be in [0, height-1])", fn, o->cy);
    if (o->depth_noise == 0) o->depth_noise = 1;
    RANGE(isfinite(o->depth_noise) && o->depth_noise >= 0 && o->depth_noise <= 100,
          "%s: depth_noise is %g (must be in [0, 100])", fn, o->depth_noise);
    if (o->keypoint_noise == 0) o->keypoint_noise = 0.010;
    RANGE(isfinite(o->keypoint_noise) && o->keypoint_noise <= 1, "%s: keypoint_noise is %g (must be <= 1 m)", fn,
          o->keypoint_noise);
    if (o->keypoint_noise < 0) o->keypoint_noise = 0;
    if (o->full_points == 0) o->full_points = 20000;
    RANGE(o->full_points >= 100 && o->full_points <= 1000000, "%s: full_points is %d (must be 100..1000000)", fn,
          o->full_points);
    RANGE(o->keypoint_outlier_percent >= 0 && o->keypoint_outlier_percent <= 100,
          "%s: keypoint_outlier_percent is %d (must be 0..100)", fn, o->keypoint_outlier_percent);
    RANGE(o->skin_smoothing >= 0 && o->skin_smoothing <= 50, "%s: skin_smoothing is %d (must be 0..50)", fn,
          o->skin_smoothing);
    if (o->view_spread_deg == 0) o->view_spread_deg = 360;
    RANGE(isfinite(o->view_spread_deg) && o->view_spread_deg > 0 && o->view_spread_deg <= 360,
          "%s: view_spread_deg is %g (must be in [0, 360])", fn, o->view_spread_deg);
    RANGE(o->factored_shapes == 0 || o->factored_shapes == 1, "%s: factored_shapes is %d (must be 0 or 1)", fn,
          o->factored_shapes);
    RANGE(isfinite(o->shape_detail) && o->shape_detail >= 0 && o->shape_detail <= 1,
          "%s: shape_detail is %g (must be in [0, 1])", fn, o->shape_detail);
    RANGE(o->factored_shapes || o->shape_detail == 0,
          "%s: shape_detail is %g but factored_shapes is 0 (the detail scales the factored population's "
          "own deviations)", fn, o->shape_detail);
    RANGE(o->left_fraction_percent >= 0 && o->left_fraction_percent <= 100,
          "%s: left_fraction_percent is %d (must be 0..100)", fn, o->left_fraction_percent);
    RANGE(o->first_subject >= 0 && o->first_subject <= 100000000 - o->subjects,
          "%s: first_subject is %d (must be 0..%d)", fn, o->first_subject, 100000000 - o->subjects);
#undef RANGE
    o->clean = o->clean != 0;
    o->full_visibility = o->full_visibility != 0;
    o->no_forearm = o->no_forearm != 0;
    o->no_wall = o->no_wall != 0;
    return HS_OK;
}

/* ---- the generator state ----------------------------------------------------------- */

#define FA_AROUND 40
#define FA_ALONG 8

typedef struct gen {
    hs_synth_options o;
    hs__synth_camera cam;
    hs__template_data t;
    hs_model *m;
    hs__synth_dense d;
    int32_t *flipped; /* faces with the opposite winding (left hands) */
    double *posed;    /* 3*d.nv */
    double *fa_rest, *fa_posed; /* forearm vertices */
    int32_t fa_faces[3 * 2 * FA_AROUND * FA_ALONG];
    hs__synth_zbuf zb;
    uint16_t *depth;
    double *pts, *nrm;  /* full-visibility samples */
    double *cdf;        /* triangle areas, cumulative */
    char path[4200], sdir[4200];
} gen;

/* the forearm: an elliptic tube from just inside the wrist opening 15 cm
 * outwards, widening a little, in the model frame of the subject */
static void forearm_build(gen *g, const hs__synth_subject *s) {
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9}, ymean = 0;
    int n = 0;
    for (int v = 0; v < g->d.nv; v++)
        if (g->d.bnd[v]) {
            for (int c = 0; c < 3; c++) { lo[c] = fmin(lo[c], s->v[3 * v + c]); hi[c] = fmax(hi[c], s->v[3 * v + c]); }
            ymean += s->v[3 * v + 1];
            n++;
        }
    ymean /= n > 0 ? n : 1;
    double cx = 0.5 * (lo[0] + hi[0]), cz = 0.5 * (lo[2] + hi[2]);
    double ax = 0.5 * (hi[0] - lo[0]) * 0.97, az = 0.5 * (hi[2] - lo[2]) * 0.97;
    for (int k = 0; k <= FA_ALONG; k++) {
        double t = (double)k / FA_ALONG;
        double y = ymean + 0.004 - t * 0.154, sc = 1.0 + 0.08 * t;
        for (int a = 0; a < FA_AROUND; a++) {
            double ph = 6.283185307179586477 * a / FA_AROUND;
            double *p = g->fa_rest + 3 * (k * FA_AROUND + a);
            p[0] = cx + sc * ax * cos(ph);
            p[1] = y;
            p[2] = cz + sc * az * sin(ph);
        }
    }
    int q = 0;
    for (int k = 0; k < FA_ALONG; k++)
        for (int a = 0; a < FA_AROUND; a++) {
            int32_t i0 = k * FA_AROUND + a, i1 = k * FA_AROUND + (a + 1) % FA_AROUND;
            int32_t i2 = i0 + FA_AROUND, i3 = i1 + FA_AROUND;
            g->fa_faces[q++] = i0; g->fa_faces[q++] = i1; g->fa_faces[q++] = i2;
            g->fa_faces[q++] = i1; g->fa_faces[q++] = i3; g->fa_faces[q++] = i2;
        }
}

static void lbs_dense(const gen *g, const hs__fk *fk, const double *L, const double *V, double *P) {
    for (int v = 0; v < g->d.nv; v++) {
        const double *x = V + 3 * v, *w = g->d.w + (size_t)v * HS_NUM_JOINTS;
        double acc[3] = {0, 0, 0};
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            if (w[j] == 0) continue;
            double r[3], o[3];
            hs__v3_sub(x, &L[3 * j], r);
            hs__m3_mul_v(&fk->B[9 * j], r, o);
            for (int c = 0; c < 3; c++) acc[c] += w[j] * (o[c] + fk->g[3 * j + c]);
        }
        memcpy(P + 3 * v, acc, sizeof acc);
    }
}

/* place the hand: centroid depth in [0.32, 0.68] m, at a random image
 * position that keeps every surface vertex inside the image */
static void place(gen *g, hs__rng *r, const hs__synth_subject *s, double *theta, hs__fk *fk) {
    const hs__synth_camera *c = &g->cam;
    theta[0] = theta[1] = theta[2] = 0;
    hs__fk_compute(g->m, s->joints, theta, fk);
    lbs_dense(g, fk, s->joints, s->v, g->posed);
    double cen[3] = {0, 0, 0}, ext[2] = {0, 0};
    for (int v = 0; v < g->d.nv; v++)
        for (int k = 0; k < 3; k++) cen[k] += g->posed[3 * v + k] / g->d.nv;
    for (int v = 0; v < g->d.nv; v++)
        for (int k = 0; k < 2; k++) ext[k] = fmax(ext[k], fabs(g->posed[3 * v + k] - cen[k]));
    double zc = hs__rng_range(r, 0.32, 0.68);
    double mx = 0, my = 0;
    for (int attempt = 0; attempt < 40; attempt++) {
        double margin = 4;
        double hx = c->fx * ext[0] / (zc - 0.06) + margin, hy = c->fy * ext[1] / (zc - 0.06) + margin;
        double lox = hx, hix = c->width - 1 - hx, loy = hy, hiy = c->height - 1 - hy;
        double u = lox <= hix ? hs__rng_range(r, lox, hix) : c->cx;
        double v = loy <= hiy ? hs__rng_range(r, loy, hiy) : c->cy;
        mx = (u - c->cx) * zc / c->fx;
        my = (v - c->cy) * zc / c->fy;
        int ok = 1;
        for (int q = 0; q < g->d.nv && ok; q++) {
            double X = g->posed[3 * q] - cen[0] + mx, Y = g->posed[3 * q + 1] - cen[1] + my;
            double Z = g->posed[3 * q + 2] - cen[2] + zc;
            double pu = c->fx * X / Z + c->cx, pv = c->fy * Y / Z + c->cy;
            ok = Z > 0.1 && pu >= 1 && pv >= 1 && pu <= c->width - 2 && pv <= c->height - 2;
        }
        if (ok) break;
        zc = fmin(zc + 0.03, 1.5);
    }
    theta[0] = mx - cen[0];
    theta[1] = my - cen[1];
    theta[2] = zc - cen[2];
    hs__fk_compute(g->m, s->joints, theta, fk);
    lbs_dense(g, fk, s->joints, s->v, g->posed);
}

static json_t *params_json(const hs__synth_params *p) {
    json_t *o = json_object();
    json_object_set_new(o, "hand_length", json_real(p->hand_length));
    json_object_set_new(o, "scale", json_real(p->scale));
    json_object_set_new(o, "palm_width_wrist", json_real(p->palm_width_wrist));
    json_object_set_new(o, "palm_width_knuckles", json_real(p->palm_width_knuckles));
    json_object_set_new(o, "palm_length", json_real(p->palm_length));
    json_object_set_new(o, "palm_thick_dorsal", json_real(p->palm_thick_dorsal));
    json_object_set_new(o, "palm_thick_palmar", json_real(p->palm_thick_palmar));
    json_object_set_new(o, "bone_scale", jarr(p->bone_scale, HS_NUM_JOINTS));
    json_object_set_new(o, "width0", jarr(p->width0, HS_NUM_JOINTS));
    json_object_set_new(o, "width1", jarr(p->width1, HS_NUM_JOINTS));
    json_object_set_new(o, "thick0", jarr(p->thick0, HS_NUM_JOINTS));
    json_object_set_new(o, "thick1", jarr(p->thick1, HS_NUM_JOINTS));
    json_object_set_new(o, "knuckle_height", jarr(p->knuckle_height, HS_NUM_JOINTS));
    json_object_set_new(o, "knuckle_sigma", jarr(p->knuckle_sigma, HS_NUM_JOINTS));
    json_object_set_new(o, "tip_fullness", jarr(p->tip_fullness, 5));
    return o;
}

/* prefix + n zero-padded to at least `width` digits (width <= 9) */
static void padded(char *buf, size_t cap, const char *prefix, int n, int width) {
    char num[16];
    snprintf(num, sizeof num, "%d", n);
    size_t len = strlen(num), pl = strlen(prefix), z = (size_t)width > len ? (size_t)width - len : 0;
    if (pl + z + len + 1 > cap) { snprintf(buf, cap, "%s%s", prefix, num); return; }
    memcpy(buf, prefix, pl);
    memset(buf + pl, '0', z);
    memcpy(buf + pl + z, num, len + 1);
}

static hs_status pathf(char *buf, size_t cap, const char *fmt, const char *a, const char *b) {
    int n = snprintf(buf, cap, fmt, a, b);
    if (n < 0 || (size_t)n >= cap) return hs__error(HS_ERR_OUT_OF_RANGE, "hs_synth_dataset: path too long: '%s'", a);
    return HS_OK;
}

/* area-weighted samples of the posed surface with outward normals */
static void sample_surface(gen *g, const int32_t *F, hs__rng *r, int n, double sigma) {
    const double *P = g->posed;
    double acc = 0;
    for (int t = 0; t < g->d.nf; t++) {
        double e1[3], e2[3], c[3];
        hs__v3_sub(P + 3 * F[3 * t + 1], P + 3 * F[3 * t], e1);
        hs__v3_sub(P + 3 * F[3 * t + 2], P + 3 * F[3 * t], e2);
        hs__v3_cross(e1, e2, c);
        acc += 0.5 * hs__v3_norm(c);
        g->cdf[t] = acc;
    }
    for (int i = 0; i < n; i++) {
        double u = hs__rng_uniform(r) * acc;
        int lo = 0, hi = g->d.nf - 1;
        while (lo < hi) { int mid = (lo + hi) / 2; if (g->cdf[mid] < u) lo = mid + 1; else hi = mid; }
        const double *A = P + 3 * F[3 * lo], *B = P + 3 * F[3 * lo + 1], *C = P + 3 * F[3 * lo + 2];
        double s1 = sqrt(hs__rng_uniform(r)), s2 = hs__rng_uniform(r);
        double a = 1 - s1, b = s1 * (1 - s2), cc = s1 * s2;
        double e1[3], e2[3], nn[3];
        hs__v3_sub(B, A, e1);
        hs__v3_sub(C, A, e2);
        hs__v3_cross(e1, e2, nn);
        double l = hs__v3_norm(nn);
        if (l > 0) for (int k = 0; k < 3; k++) nn[k] /= l;
        double off = sigma > 0 ? sigma * hs__rng_normal(r) : 0;
        for (int k = 0; k < 3; k++) {
            g->pts[3 * i + k] = a * A[k] + b * B[k] + cc * C[k] + off * nn[k];
            g->nrm[3 * i + k] = nn[k];
        }
    }
}

static hs_status write_frame(gen *g, const hs__synth_subject *s, int gi, int f, int left, const char *sname,
                             const char *fname) {
    const hs_synth_options *o = &g->o;
    hs__rng r;
    hs__rng_seed(&r, o->seed, (uint64_t)gi, (uint64_t)f, 0xf4a3e);
    double theta[HS__MAX_DOFS];
    const char *kind;
    hs__synth_pose_sample(g->m, &r, theta, &kind);
    double centre = 0, spread = 2 * 3.14159265358979323846;
    if (o->view_spread_deg < 360) { /* the subject's own side, from a stream of its own */
        hs__rng rs;
        hs__rng_seed(&rs, o->seed, (uint64_t)gi, 0, 0x5a1de);
        centre = hs__rng_range(&rs, 0, spread);
        spread = o->view_spread_deg * 3.14159265358979323846 / 180;
    }
    hs__synth_view_sample(&r, centre, spread, theta + 3);
    hs__fk fk;
    place(g, &r, s, theta, &fk);
    double kp[3 * HS_NUM_JOINTS], kpn[3 * HS_NUM_JOINTS];
    memcpy(kp, fk.g, sizeof kp);
    for (int v = 0; v < FA_AROUND * (FA_ALONG + 1); v++) {
        double o3[3];
        const double *x = g->fa_rest + 3 * v;
        hs__m3_mul_v(&fk.B[0], x, o3);
        for (int c = 0; c < 3; c++) g->fa_posed[3 * v + c] = o3[c] + fk.g[c];
    }
    const int32_t *F = g->d.f;
    if (left) { /* mirror everything into the actual (left-hand) camera frame */
        for (int v = 0; v < g->d.nv; v++) g->posed[3 * v] = -g->posed[3 * v];
        for (int v = 0; v < FA_AROUND * (FA_ALONG + 1); v++) g->fa_posed[3 * v] = -g->fa_posed[3 * v];
        for (int j = 0; j < HS_NUM_JOINTS; j++) kp[3 * j] = -kp[3 * j];
        F = g->flipped;
    }
    for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) kpn[i] = kp[i] + o->keypoint_noise * hs__rng_normal(&r);
    /* gross tracker errors, from their own stream: the same seed gives the
     * same scans with and without them */
    int8_t outlier[HS_NUM_JOINTS] = {0};
    if (o->keypoint_outlier_percent > 0) {
        hs__rng ro;
        hs__rng_seed(&ro, o->seed, (uint64_t)gi, (uint64_t)f, 0x0a71e5);
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            double u = hs__rng_uniform(&ro), len = hs__rng_range(&ro, 0.03, 0.06), dir[3], l = 0;
            for (int c = 0; c < 3; c++) dir[c] = hs__rng_normal(&ro), l += dir[c] * dir[c];
            if (!(u * 100 < o->keypoint_outlier_percent) || !(l > 0)) continue;
            outlier[j] = 1;
            for (int c = 0; c < 3; c++) kpn[3 * j + c] += len * dir[c] / sqrt(l);
        }
    }
    double plane[4] = {0, 0, 1, 1};
    {
        double nx = hs__rng_range(&r, -0.25, 0.25), ny = hs__rng_range(&r, -0.25, 0.25);
        double l = sqrt(nx * nx + ny * ny + 1);
        plane[0] = nx / l; plane[1] = ny / l; plane[2] = 1 / l;
        plane[3] = hs__rng_range(&r, 1.0, 1.5) / l;
    }
    hs_status st = HS_OK;
    char data_name[64], true_name[64], json_name[64];
    snprintf(data_name, sizeof data_name, "%s.%s", fname, o->full_visibility ? "ply" : "png");
    snprintf(true_name, sizeof true_name, "%s_true.ply", fname);
    snprintf(json_name, sizeof json_name, "%s.json", fname);
    /* data */
    HS_TRY(pathf(g->path, sizeof g->path, "%s/%s", g->sdir, data_name));
    if (o->full_visibility) {
        double sigma = o->clean ? 0 : o->depth_noise * hs__synth_sigma_z(0.4, 0);
        sample_surface(g, F, &r, o->full_points, sigma);
        st = hs__synth_write_ply_points(g->path, (size_t)o->full_points, g->pts, g->nrm);
    } else {
        hs__synth_zbuf_clear(&g->cam, &g->zb);
        hs__synth_raster(&g->cam, g->d.nv, g->posed, g->d.nf, F, HS__LABEL_HAND, &g->zb);
        if (!o->no_forearm)
            hs__synth_raster(&g->cam, FA_AROUND * (FA_ALONG + 1), g->fa_posed, 2 * FA_AROUND * FA_ALONG,
                             g->fa_faces, HS__LABEL_ARM, &g->zb);
        if (!o->no_wall) hs__synth_wall(&g->cam, plane, &g->zb);
        hs__synth_sensor sensor = {o->clean, o->depth_noise, 0.001};
        hs__synth_sensor_apply(&g->cam, &sensor, &g->zb, &r, g->depth);
        st = hs__synth_write_png16(g->path, g->cam.width, g->cam.height, g->depth);
    }
    if (st != HS_OK) return st;
    char data_path[4200];
    memcpy(data_path, g->path, sizeof data_path);
    HS_TRY(pathf(g->path, sizeof g->path, "%s/%s", g->sdir, true_name));
    st = hs__synth_write_ply_mesh(g->path, g->d.nv, g->posed, g->d.nf, F);
    if (st != HS_OK) { remove(data_path); return st; }
    char true_path[4200];
    memcpy(true_path, g->path, sizeof true_path);

    /* the sidecar */
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string("handshape.scan/1"));
    json_t *in = json_object();
    json_object_set_new(in, "width", json_integer(g->cam.width));
    json_object_set_new(in, "height", json_integer(g->cam.height));
    json_object_set_new(in, "fx", json_real(g->cam.fx));
    json_object_set_new(in, "fy", json_real(g->cam.fy));
    json_object_set_new(in, "cx", json_real(g->cam.cx));
    json_object_set_new(in, "cy", json_real(g->cam.cy));
    json_object_set_new(root, "intrinsics", in);
    json_object_set_new(root, "depth_scale", json_real(0.001));
    json_object_set_new(root, "hand", json_string(left ? "left" : "right"));
    json_object_set_new(root, "subject", json_string(sname));
    if (o->full_visibility) json_object_set_new(root, "points", json_string(data_name));
    else json_object_set_new(root, "depth", json_string(data_name));
    json_t *init = json_object();
    json_object_set_new(init, "keypoints", jjoints(kpn));
    json_object_set_new(root, "init", init);
    json_t *gt = json_object();
    char gen_name[64];
    snprintf(gen_name, sizeof gen_name, "handshape synth %s", hs_version_string());
    json_object_set_new(gt, "generator", json_string(gen_name));
    json_object_set_new(gt, "seed", json_integer((json_int_t)o->seed));
    json_object_set_new(gt, "subject_index", json_integer(gi));
    json_object_set_new(gt, "frame_index", json_integer(f));
    json_t *pose = json_object();
    json_object_set_new(pose, "theta", jarr(theta, (size_t)g->m->ndof));
    json_object_set_new(pose, "kind", json_string(kind));
    json_object_set_new(gt, "pose", pose);
    json_object_set_new(gt, "keypoints", jjoints(kp));
    json_object_set_new(gt, "keypoint_noise", json_real(o->keypoint_noise));
    if (o->keypoint_outlier_percent > 0) {
        json_t *lost = json_array();
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (outlier[j]) json_array_append_new(lost, json_string(hs__joint_names[j]));
        json_object_set_new(gt, "keypoint_outliers", lost);
    }
    json_object_set_new(gt, "surface", json_string(true_name));
    json_object_set_new(gt, "neutral_surface", json_string("neutral_true.ply"));
    json_object_set_new(gt, "neutral_joints", jjoints(s->joints));
    json_object_set_new(gt, "subject_params", params_json(&s->p));
    json_object_set_new(gt, "hand_length", json_real(s->hand_length));
    double R[9], M[16];
    memcpy(R, fk.B, sizeof R);
    double tr[3] = {theta[0], theta[1], theta[2]};
    if (left) { R[0] = -R[0]; R[1] = -R[1]; R[2] = -R[2]; tr[0] = -tr[0]; }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) M[4 * i + j] = R[3 * i + j];
        M[4 * i + 3] = tr[i];
    }
    M[12] = M[13] = M[14] = 0; M[15] = 1;
    json_t *cfm = json_object();
    json_object_set_new(cfm, "rotation", jarr(R, 9));
    json_object_set_new(cfm, "translation", jarr(tr, 3));
    json_object_set_new(cfm, "matrix", jarr(M, 16));
    json_object_set_new(gt, "camera_from_model", cfm);
    json_object_set_new(gt, "mirrored", json_boolean(left));
    json_object_set_new(gt, "forearm", json_boolean(!o->no_forearm && !o->full_visibility));
    json_t *bg = json_object();
    json_object_set_new(bg, "wall", json_boolean(!o->no_wall && !o->full_visibility));
    if (!o->no_wall && !o->full_visibility) json_object_set_new(bg, "plane", jarr(plane, 4));
    json_object_set_new(gt, "background", bg);
    json_t *sen = json_object();
    json_object_set_new(sen, "clean", json_boolean(o->clean));
    json_object_set_new(sen, "depth_noise", json_real(o->depth_noise));
    json_object_set_new(sen, "model",
                        json_string(o->full_visibility
                                        ? "points on the whole true surface, offset along the normal by N(0, (depth_noise * 1.2 mm)^2) unless clean"
                                        : "sigma_z = depth_noise * (1.2 mm + 1.9 mm (z/m - 0.4)^2 + 0.1 mm / sqrt(z/m) theta^2 / (pi/2 - theta)^2); "
                                          "dropouts past 70 deg incidence and at silhouettes; flying pixels; holes; 1 mm quantization"));
    json_object_set_new(gt, "sensor", sen);
    json_object_set_new(root, "ground_truth", gt);
    st = pathf(g->path, sizeof g->path, "%s/%s", g->sdir, json_name);
    if (st == HS_OK) st = hs__synth_write_json(g->path, root);
    json_decref(root);
    if (st != HS_OK) { remove(data_path); remove(true_path); }
    return st;
}

static void gen_free(gen *g) {
    hs__template_free(&g->t);
    hs_model_destroy(g->m);
    hs__synth_dense_free(&g->d);
    free(g->flipped); free(g->posed); free(g->fa_rest); free(g->fa_posed);
    hs__synth_zbuf_free(&g->zb);
    free(g->depth); free(g->pts); free(g->nrm); free(g->cdf);
}

static hs_status write_recipe(gen *g, const char *folder) {
    const hs_synth_options *o = &g->o;
    json_t *r = json_object();
    json_object_set_new(r, "format", json_string("handshape.synth/1"));
    char gen_name[64];
    snprintf(gen_name, sizeof gen_name, "handshape synth %s", hs_version_string());
    json_object_set_new(r, "generator", json_string(gen_name));
    json_object_set_new(r, "seed", json_integer((json_int_t)o->seed));
    json_object_set_new(r, "subjects", json_integer(o->subjects));
    json_object_set_new(r, "frames_per_subject", json_integer(o->frames_per_subject));
    json_object_set_new(r, "first_subject", json_integer(o->first_subject));
    json_object_set_new(r, "width", json_integer(o->width));
    json_object_set_new(r, "height", json_integer(o->height));
    json_object_set_new(r, "fx", json_real(o->fx));
    json_object_set_new(r, "fy", json_real(o->fy));
    json_object_set_new(r, "cx", json_real(o->cx));
    json_object_set_new(r, "cy", json_real(o->cy));
    json_object_set_new(r, "depth_noise", json_real(o->depth_noise));
    json_object_set_new(r, "keypoint_noise", json_real(o->keypoint_noise));
    json_object_set_new(r, "keypoint_outlier_percent", json_integer(o->keypoint_outlier_percent));
    json_object_set_new(r, "clean", json_boolean(o->clean));
    json_object_set_new(r, "full_visibility", json_boolean(o->full_visibility));
    json_object_set_new(r, "full_points", json_integer(o->full_points));
    json_object_set_new(r, "left_fraction_percent", json_integer(o->left_fraction_percent));
    json_object_set_new(r, "skin_smoothing", json_integer(o->skin_smoothing));
    json_object_set_new(r, "view_spread_deg", json_real(o->view_spread_deg));
    if (o->factored_shapes) { /* only then, so the default population's recipe is as it was */
        json_object_set_new(r, "factored_shapes", json_true());
        json_object_set_new(r, "shape_detail", json_real(o->shape_detail));
    }
    json_object_set_new(r, "forearm", json_boolean(!o->no_forearm));
    json_object_set_new(r, "wall", json_boolean(!o->no_wall));
    json_object_set_new(r, "true_surface_vertices", json_integer(g->d.nv));
    json_object_set_new(r, "true_surface_triangles", json_integer(g->d.nf));
    json_object_set_new(r, "model_control_vertices", json_integer(g->t.nv));
    hs_status st = pathf(g->path, sizeof g->path, "%s/%s", folder, "synth.json");
    if (st == HS_OK) st = hs__synth_write_json(g->path, r);
    json_decref(r);
    return st;
}

hs_status hs_synth_dataset(const char *folder, const hs_synth_options *opt, hs_progress_fn progress, void *user) {
    const char *fn = "hs_synth_dataset";
    const double t_start = hs__now();
    HS_TRY(hs__check_ptr(folder, fn, "folder"));
    if (!folder[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: folder is empty", fn);
    if (strlen(folder) > 4000) return hs__error(HS_ERR_OUT_OF_RANGE, "%s: folder path is too long", fn);
    gen *g = hs__calloc(1, sizeof *g, "synth state");
    if (!g) return HS_ERR_NO_MEMORY;
    hs_status st = check_opt(opt, &g->o);
    if (st != HS_OK) { free(g); return st; }
    const hs_synth_options *o = &g->o;
    g->cam = (hs__synth_camera){o->width, o->height, o->fx, o->fy, o->cx, o->cy};
    hs__synth_subject subj = {0};
    if ((st = make_dir(folder)) != HS_OK) goto done;
    if ((st = hs__template_build(&g->t)) != HS_OK) goto done;
    if ((st = hs_model_create_template(&g->m)) != HS_OK) goto done;
    if ((st = hs__synth_dense_build(&g->t, 2, o->skin_smoothing, &g->d)) != HS_OK) goto done;
    g->flipped = hs__alloc((size_t)g->d.nf * 3, sizeof *g->flipped, "synth faces");
    g->posed = hs__alloc((size_t)g->d.nv * 3, sizeof *g->posed, "synth posed mesh");
    g->fa_rest = hs__alloc(3 * FA_AROUND * (FA_ALONG + 1), sizeof(double), "synth forearm");
    g->fa_posed = hs__alloc(3 * FA_AROUND * (FA_ALONG + 1), sizeof(double), "synth forearm");
    if (!g->flipped || !g->posed || !g->fa_rest || !g->fa_posed) { st = HS_ERR_NO_MEMORY; goto done; }
    for (int t = 0; t < g->d.nf; t++) {
        g->flipped[3 * t] = g->d.f[3 * t];
        g->flipped[3 * t + 1] = g->d.f[3 * t + 2];
        g->flipped[3 * t + 2] = g->d.f[3 * t + 1];
    }
    if (o->full_visibility) {
        g->pts = hs__alloc((size_t)o->full_points * 3, sizeof(double), "synth points");
        g->nrm = hs__alloc((size_t)o->full_points * 3, sizeof(double), "synth points");
        g->cdf = hs__alloc((size_t)g->d.nf, sizeof(double), "synth areas");
        if (!g->pts || !g->nrm || !g->cdf) { st = HS_ERR_NO_MEMORY; goto done; }
    } else {
        if ((st = hs__synth_zbuf_alloc(&g->cam, &g->zb)) != HS_OK) goto done;
        g->depth = hs__alloc((size_t)o->width * o->height, sizeof *g->depth, "synth depth image");
        if (!g->depth) { st = HS_ERR_NO_MEMORY; goto done; }
    }
    if ((st = write_recipe(g, folder)) != HS_OK) goto done;
    int last = o->first_subject + o->subjects - 1, sw = 3, fw = 2;
    for (int x = last; x >= 1000; x /= 10) sw++;
    for (int x = o->frames_per_subject - 1; x >= 100; x /= 10) fw++;
    int total = o->subjects * o->frames_per_subject, step = 0;
    for (int si = 0; si < o->subjects; si++) {
        int gi = o->first_subject + si;
        char sname[32];
        padded(sname, sizeof sname, "subject_", gi, sw);
        hs__synth_params p;
        if (o->factored_shapes) hs__synth_params_sample_factored(o->seed, gi, o->shape_detail, &p);
        else hs__synth_params_sample(o->seed, gi, &p);
        hs__synth_subject_free(&subj);
        if ((st = hs__synth_subject_build(&g->t, &g->d, &p, &subj)) != HS_OK) goto done;
        hs__rng hr;
        hs__rng_seed(&hr, o->seed, (uint64_t)gi, 0x4a4d, 7);
        int left = hs__rng_uniform(&hr) * 100 < o->left_fraction_percent;
        if ((st = pathf(g->sdir, sizeof g->sdir, "%s/%s", folder, sname)) != HS_OK) goto done;
        if ((st = make_dir(g->sdir)) != HS_OK) goto done;
        forearm_build(g, &subj);
        for (int f = 0; f < o->frames_per_subject; f++) {
            char fname[32], what[80];
            padded(fname, sizeof fname, "frame_", f, fw);
            snprintf(what, sizeof what, "%s/%s", sname, fname);
            hs_progress pr = {"synth", 0, 1, step, total, 0.0, hs__now() - t_start, what};
            if (progress && progress(user, &pr)) {
                st = hs__error(HS_ERR_CANCELLED, "%s: cancelled by the progress callback at %s", fn, what);
                goto done;
            }
            if (f == 0) {
                if ((st = pathf(g->path, sizeof g->path, "%s/%s", g->sdir, "neutral_true.ply")) != HS_OK) goto done;
                if ((st = hs__synth_write_ply_mesh(g->path, g->d.nv, subj.v, g->d.nf, g->d.f)) != HS_OK) goto done;
            }
            if ((st = write_frame(g, &subj, gi, f, left, sname, fname)) != HS_OK) goto done;
            step++;
        }
    }
    hs_progress done_pr = {"synth", 0, 1, total, total, 0.0, hs__now() - t_start, "done"};
    if (progress && progress(user, &done_pr)) {
        st = hs__error(HS_ERR_CANCELLED, "%s: cancelled by the progress callback at the end", fn);
        goto done;
    }
    hs__clear_error();
done:
    hs__synth_subject_free(&subj);
    gen_free(g);
    free(g);
    return st;
}
