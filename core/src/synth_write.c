/*
 * synth_write.c — the synthetic dataset's files: 16-bit greyscale PNG
 * (libpng), binary little-endian PLY meshes and point clouds, JSON sidecars
 * (jansson). Each file is written to "<path>.tmp" and renamed over the
 * target when complete, so a reader never sees a half-written file.
 * Output bytes depend only on the values given (no time stamps, no
 * locale: jansson formats reals locale-independently).
 */
#include "synth.h"

#include <errno.h>
#include <jansson.h>
#include <png.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- PNG ---------------------------------------------------------------------- */

static void png_err(png_structp png, png_const_charp msg) {
    (void)msg;
    png_longjmp(png, 1);
}
static void png_warn(png_structp png, png_const_charp msg) { (void)png; (void)msg; }

static int png_encode(FILE *fp, int w, int h, const uint16_t *px, unsigned char *row) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, png_err, png_warn);
    if (!png) return 0;
    png_infop info = png_create_info_struct(png);
    if (!info) { png_destroy_write_struct(&png, NULL); return 0; }
    if (setjmp(png_jmpbuf(png))) { png_destroy_write_struct(&png, &info); return 0; }
    png_init_io(png, fp);
    png_set_compression_level(png, 3);
    /* Up only: libpng unfilters Sub, Average and Paeth rows byte by byte
     * through a loop-carried dependency, Up rows without one; on depth
     * frames adaptive filtering saves ~1 % of the file and costs ~10 % of
     * the decode (bench_scan's filter variants). */
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < h; y++) {
        const uint16_t *src = px + (size_t)y * w;
        for (int x = 0; x < w; x++) { row[2 * x] = (unsigned char)(src[x] >> 8); row[2 * x + 1] = (unsigned char)(src[x] & 0xff); }
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    return 1;
}

hs_status hs__synth_write_png16(const char *path, int w, int h, const uint16_t *px) {
    unsigned char *row = hs__alloc((size_t)w, 2, "png row");
    if (!row) return HS_ERR_NO_MEMORY;
    hs__atomic_file af;
    hs_status st = hs__atomic_open("synth", path, &af);
    if (st != HS_OK) { free(row); return st; }
    FILE *fp = af.fp;
    int ok = png_encode(fp, w, h, px, row);
    free(row);
    return hs__atomic_commit("synth", path, &af, !ok);
}

/* ---- PLY ----------------------------------------------------------------------- */

static void put_f32(unsigned char *b, double v) {
    float f = (float)v;
    uint32_t u;
    memcpy(&u, &f, 4);
    b[0] = (unsigned char)u; b[1] = (unsigned char)(u >> 8); b[2] = (unsigned char)(u >> 16); b[3] = (unsigned char)(u >> 24);
}
static void put_i32(unsigned char *b, int32_t v) {
    uint32_t u = (uint32_t)v;
    b[0] = (unsigned char)u; b[1] = (unsigned char)(u >> 8); b[2] = (unsigned char)(u >> 16); b[3] = (unsigned char)(u >> 24);
}

hs_status hs__synth_write_ply_mesh(const char *path, int nv, const double *v, int nf, const int32_t *f) {
    hs__atomic_file af;
    HS_TRY(hs__atomic_open("synth", path, &af));
    FILE *fp = af.fp;
    fprintf(fp,
            "ply\nformat binary_little_endian 1.0\ncomment handshape synth: true surface, metres\n"
            "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
            "element face %d\nproperty list uchar int vertex_indices\nend_header\n",
            nv, nf);
    unsigned char b[13];
    for (int i = 0; i < nv; i++) {
        for (int c = 0; c < 3; c++) put_f32(b + 4 * c, v[3 * i + c]);
        fwrite(b, 1, 12, fp);
    }
    for (int i = 0; i < nf; i++) {
        b[0] = 3;
        for (int c = 0; c < 3; c++) put_i32(b + 1 + 4 * c, f[3 * i + c]);
        fwrite(b, 1, 13, fp);
    }
    return hs__atomic_commit("synth", path, &af, 0);
}

hs_status hs__synth_write_ply_points(const char *path, size_t n, const double *p, const double *nrm) {
    hs__atomic_file af;
    HS_TRY(hs__atomic_open("synth", path, &af));
    FILE *fp = af.fp;
    fprintf(fp,
            "ply\nformat binary_little_endian 1.0\ncomment handshape synth: complete-visibility points, metres\n"
            "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\nend_header\n",
            n);
    unsigned char b[24];
    for (size_t i = 0; i < n; i++) {
        for (int c = 0; c < 3; c++) { put_f32(b + 4 * c, p[3 * i + c]); put_f32(b + 12 + 4 * c, nrm[3 * i + c]); }
        fwrite(b, 1, 24, fp);
    }
    return hs__atomic_commit("synth", path, &af, 0);
}

/* ---- JSON ---------------------------------------------------------------------- */

static int dump_cb(const char *buf, size_t size, void *data) {
    return fwrite(buf, 1, size, (FILE *)data) == size ? 0 : -1;
}

hs_status hs__synth_write_json(const char *path, const void *json) {
    hs__atomic_file af;
    HS_TRY(hs__atomic_open("synth", path, &af));
    FILE *fp = af.fp;
    int rc = json_dump_callback((const json_t *)json, dump_cb, fp,
                                JSON_INDENT(1) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    if (rc == 0) fputc('\n', fp);
    return hs__atomic_commit("synth", path, &af, rc != 0);
}
