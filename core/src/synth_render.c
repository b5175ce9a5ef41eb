/*
 * synth_render.c — the synthetic depth camera: a z-buffer rasterizer that
 * computes, at each pixel centre inside a projected triangle, the exact
 * depth of the pixel's ray hitting the triangle's plane; a background wall;
 * and a Kinect-class sensor model:
 *   - axial noise sigma(z, theta) = 1.2 mm + 1.9 mm (z/m - 0.4)^2
 *       + 0.1 mm / sqrt(z/m) * theta^2 / (pi/2 - theta)^2   (Nguyen, Izadi &
 *     Lovell 2012; theta the incidence angle), times depth_noise;
 *   - dropouts at grazing angles (probability rising from 0 at 70 degrees
 *     to 1 at 88) and at silhouettes (pixels with a 4-neighbour across a
 *     depth jump of more than 15 mm, random);
 *   - flying pixels at silhouettes: some edge pixels take a depth between
 *     the foreground and the background (the wall);
 *   - a few small random holes on the hand;
 *   - quantization to the storage unit (1 mm), 0 = no data.
 */
#include "synth.h"

#include <stdlib.h>
#include <string.h>

hs_status hs__synth_zbuf_alloc(const hs__synth_camera *cam, hs__synth_zbuf *zb) {
    size_t n = (size_t)cam->width * (size_t)cam->height;
    zb->z = hs__alloc(n, sizeof *zb->z, "depth buffer");
    zb->cosi = hs__alloc(n, sizeof *zb->cosi, "depth buffer");
    zb->label = hs__alloc(n, 1, "depth buffer");
    if (!zb->z || !zb->cosi || !zb->label) { hs__synth_zbuf_free(zb); return HS_ERR_NO_MEMORY; }
    return HS_OK;
}

void hs__synth_zbuf_free(hs__synth_zbuf *zb) {
    free(zb->z); free(zb->cosi); free(zb->label);
    zb->z = NULL; zb->cosi = NULL; zb->label = NULL;
}

void hs__synth_zbuf_clear(const hs__synth_camera *cam, hs__synth_zbuf *zb) {
    size_t n = (size_t)cam->width * (size_t)cam->height;
    for (size_t i = 0; i < n; i++) { zb->z[i] = 0; zb->cosi[i] = 0; }
    memset(zb->label, 0, n);
}

void hs__synth_raster(const hs__synth_camera *cam, int nv, const double *v, int nf,
                      const int32_t *f, uint8_t label, hs__synth_zbuf *zb) {
    const int W = cam->width, H = cam->height;
    const double ifx = 1.0 / cam->fx, ify = 1.0 / cam->fy;
    for (int t = 0; t < nf; t++) {
        const double *P0 = v + 3 * f[3 * t], *P1 = v + 3 * f[3 * t + 1], *P2 = v + 3 * f[3 * t + 2];
        if (P0[2] < 0.01 || P1[2] < 0.01 || P2[2] < 0.01) continue;
        double u0 = cam->fx * P0[0] / P0[2] + cam->cx, v0 = cam->fy * P0[1] / P0[2] + cam->cy;
        double u1 = cam->fx * P1[0] / P1[2] + cam->cx, v1 = cam->fy * P1[1] / P1[2] + cam->cy;
        double u2 = cam->fx * P2[0] / P2[2] + cam->cx, v2 = cam->fy * P2[1] / P2[2] + cam->cy;
        double area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0);
        if (fabs(area) < 1e-12) continue;
        double umin = fmin(u0, fmin(u1, u2)), umax = fmax(u0, fmax(u1, u2));
        double vmin = fmin(v0, fmin(v1, v2)), vmax = fmax(v0, fmax(v1, v2));
        if (umax < 0 || vmax < 0 || umin > W - 1 || vmin > H - 1) continue;
        int x0 = (int)ceil(fmax(umin, 0)), x1 = (int)floor(fmin(umax, W - 1));
        int y0 = (int)ceil(fmax(vmin, 0)), y1 = (int)floor(fmin(vmax, H - 1));
        if (x0 > x1 || y0 > y1) continue;
        double e1[3], e2[3], n[3];
        hs__v3_sub(P1, P0, e1);
        hs__v3_sub(P2, P0, e2);
        hs__v3_cross(e1, e2, n);
        double nn = hs__v3_norm(n);
        if (nn <= 0) continue;
        double nd = hs__v3_dot(n, P0);
        double s = area > 0 ? 1.0 : -1.0, eps = -1e-9 * fabs(area);
        for (int y = y0; y <= y1; y++) {
            double ry = (y - cam->cy) * ify;
            for (int x = x0; x <= x1; x++) {
                double w0 = s * ((u2 - u1) * (y - v1) - (v2 - v1) * (x - u1));
                double w1 = s * ((u0 - u2) * (y - v2) - (v0 - v2) * (x - u2));
                double w2 = s * ((u1 - u0) * (y - v0) - (v1 - v0) * (x - u0));
                if (w0 < eps || w1 < eps || w2 < eps) continue;
                double rx = (x - cam->cx) * ifx;
                double den = n[0] * rx + n[1] * ry + n[2];
                if (fabs(den) < 1e-15) continue;
                double z = nd / den;
                if (!(z > 0)) continue;
                size_t i = (size_t)y * W + x;
                if (zb->label[i] != HS__LABEL_NONE && zb->z[i] <= z) continue;
                zb->z[i] = z;
                zb->cosi[i] = (float)(fabs(den) / (nn * sqrt(rx * rx + ry * ry + 1)));
                zb->label[i] = label;
            }
        }
    }
}

void hs__synth_wall(const hs__synth_camera *cam, const double plane[4], hs__synth_zbuf *zb) {
    const int W = cam->width, H = cam->height;
    for (int y = 0; y < H; y++) {
        double ry = (y - cam->cy) / cam->fy;
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            if (zb->label[i] != HS__LABEL_NONE) continue;
            double rx = (x - cam->cx) / cam->fx;
            double den = plane[0] * rx + plane[1] * ry + plane[2];
            if (den <= 1e-6) continue;
            zb->z[i] = plane[3] / den;
            zb->cosi[i] = (float)(den / sqrt(rx * rx + ry * ry + 1));
            zb->label[i] = HS__LABEL_WALL;
        }
    }
}

#define HALF_PI 1.57079632679489661923
#define DEG (3.14159265358979323846 / 180.0)

double hs__synth_sigma_z(double z, double theta) {
    if (theta > 89 * DEG) theta = 89 * DEG;
    if (theta < 0) theta = 0;
    double q = theta / (HALF_PI - theta);
    double s = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4) + 0.0001 / sqrt(fmax(z, 0.05)) * q * q;
    return s > 0.05 ? 0.05 : s;
}

#define EDGE_JUMP 0.015 /* metres: a depth discontinuity between 4-neighbours */

void hs__synth_sensor_apply(const hs__synth_camera *cam, const hs__synth_sensor *s,
                            const hs__synth_zbuf *zb, hs__rng *r, uint16_t *out) {
    const int W = cam->width, H = cam->height;
    const double inv = 1.0 / s->depth_scale;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            double z = zb->z[i];
            out[i] = 0;
            if (!(z > 0)) continue;
            if (!s->clean) {
                double c = zb->cosi[i];
                double th = acos(c > 1 ? 1 : (c < 0 ? 0 : c));
                if (th > 70 * DEG) {
                    double p = (th - 70 * DEG) / (18 * DEG);
                    p = p > 1 ? 1 : p * p;
                    if (hs__rng_uniform(r) < p) continue;
                }
                /* silhouettes: the farthest and nearest 4-neighbour */
                double zfar = -1, znear = 1e9;
                int empty = 0;
                static const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
                for (int k = 0; k < 4; k++) {
                    int xx = x + dx[k], yy = y + dy[k];
                    if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
                    double zn = zb->z[(size_t)yy * W + xx];
                    if (!(zn > 0)) { empty = 1; continue; }
                    zfar = fmax(zfar, zn);
                    znear = fmin(znear, zn);
                }
                int fg = empty || zfar > z + EDGE_JUMP, bg = znear < z - EDGE_JUMP;
                if (fg || bg) {
                    double u = hs__rng_uniform(r), a = hs__rng_range(r, 0.15, 0.85);
                    if (fg) {
                        if (u < 0.35) continue;
                        if (u < 0.60 && zfar > z + EDGE_JUMP) z += a * (zfar - z);
                    } else {
                        if (u < 0.15) continue;
                        if (u < 0.30) z += a * (znear - z);
                    }
                }
                z += s->depth_noise * hs__synth_sigma_z(z, th) * hs__rng_normal(r);
            }
            double q = floor(z * inv + 0.5);
            if (q < 1) continue;
            out[i] = q > 65535 ? 0 : (uint16_t)q;
        }
    if (s->clean) return;
    /* a few small holes on the hand */
    int holes = (int)(hs__rng_uniform(r) * 5);
    for (int h = 0; h < holes; h++) {
        size_t c = 0;
        int found = 0;
        for (int tries = 0; tries < 200 && !found; tries++) {
            c = (size_t)(hs__rng_uniform(r) * (double)W * H);
            if (c >= (size_t)W * H) c = (size_t)W * H - 1;
            found = zb->label[c] == HS__LABEL_HAND;
        }
        double rad = hs__rng_range(r, 0.8, 2.6);
        if (!found) continue;
        int cx = (int)(c % (size_t)W), cy = (int)(c / (size_t)W), R = (int)ceil(rad);
        for (int yy = cy - R; yy <= cy + R; yy++)
            for (int xx = cx - R; xx <= cx + R; xx++)
                if (xx >= 0 && yy >= 0 && xx < W && yy < H &&
                    (xx - cx) * (xx - cx) + (yy - cy) * (yy - cy) <= rad * rad)
                    out[(size_t)yy * W + xx] = 0;
    }
}
