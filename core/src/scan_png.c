/*
 * scan_png.c — depth (16-bit greyscale) and mask (8-bit greyscale) PNGs,
 * decoded from memory with libpng.
 *
 * libpng reports errors by longjmp: every libpng call sits behind one
 * setjmp, the error callback copies libpng's message, and everything
 * allocated is reachable from a struct that outlives the jump. Limits: the
 * image may declare at most HS__SCAN_MAX_DIM pixels per side
 * (png_set_user_limits, checked by libpng while reading IHDR, before any
 * image-sized allocation) and ancillary chunks at most 8 MiB each. The whole
 * stream is read to IEND, so a truncated file is an error even when its
 * image data happens to be complete.
 *
 * A depth image can be decoded on a worker thread while the caller works on
 * the rows already decoded (hs__png_depth_start, hs__png_rows_wait,
 * hs__png_finish): the header is read on the caller's thread, so a wrong
 * size or type fails at once; the rows on the worker, which publishes how
 * many are done. A libpng error in the rows jumps to the worker's own
 * setjmp and is reported by hs__png_finish on the caller's thread (the
 * last-error message is per thread).
 */
#include "scan.h"
#include "scratch.h"

#include <png.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const unsigned char *data;
    size_t size, pos;
    const char *name;
    int want_w, want_h, kind; /* kind 16: depth, 8: mask */
    png_uint_32 w, h;         /* out */
    char msg[200];
    int recorded; /* 1: hs__error already called with the message */
    /* allocated while libpng may jump: freed by the caller */
    void *pixels;
    png_bytep *rows;
} png_ctx;

static void on_error(png_structp png, png_const_charp msg) {
    png_ctx *c = png_get_error_ptr(png);
    snprintf(c->msg, sizeof c->msg, "%s", msg ? msg : "libpng error");
    png_longjmp(png, 1);
}

static void on_warning(png_structp png, png_const_charp msg) { (void)png; (void)msg; }

static void on_read(png_structp png, png_bytep out, png_size_t len) {
    png_ctx *c = png_get_io_ptr(png);
    if (len > c->size - c->pos) {
        /* png_error does not return */
        png_error(png, "truncated file (unexpected end of data)");
    }
    memcpy(out, c->data + c->pos, len);
    c->pos += len;
}

static const char *colour_name(int ct) {
    switch (ct) {
    case PNG_COLOR_TYPE_GRAY: return "greyscale";
    case PNG_COLOR_TYPE_GRAY_ALPHA: return "greyscale+alpha";
    case PNG_COLOR_TYPE_RGB: return "RGB";
    case PNG_COLOR_TYPE_RGB_ALPHA: return "RGBA";
    case PNG_COLOR_TYPE_PALETTE: return "palette";
    default: return "unknown";
    }
}

/* PNG samples are big-endian. One pass over the rows (vectorized by the
 * compiler) is ~4x cheaper than libpng's per-row png_set_swap. */
static void to_native_u16(void *pixels, size_t n) {
    const uint16_t probe = 1;
    unsigned char first;
    memcpy(&first, &probe, 1);
    if (first != 1) return; /* big-endian host */
    uint16_t *p = pixels;
    for (size_t i = 0; i < n; i++) p[i] = (uint16_t)(p[i] >> 8 | p[i] << 8);
}

/* A decode in progress: the header read, the rows to come. */
struct hs__png_rows {
    png_ctx c;
    png_structp png;
    png_infop info;
    int interlaced;
    /* the rows' progress, under mu */
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int rows_done; /* rows decoded and in native byte order */
    int need;      /* > 0: the caller waits for that many rows */
    int finished;  /* the rows' decode has returned */
    int failed;    /* a libpng error in the rows (message in c.msg) */
    int threaded;  /* 1: a worker runs (joined in hs__png_finish) */
    pthread_t thread;
};

/* Rows are published in batches: each publication takes the lock, and the
 * caller needs rows in blocks anyway. */
#define PUBLISH_ROWS 16

static void publish(hs__png_rows *r, int rows, int finished, int failed) {
    pthread_mutex_lock(&r->mu);
    r->rows_done = rows;
    r->finished |= finished;
    r->failed |= failed;
    if (r->finished || (r->need > 0 && rows >= r->need)) pthread_cond_signal(&r->cv);
    pthread_mutex_unlock(&r->mu);
}

/* The rows and the rest of the stream (to IEND). Nothing local is used
 * after a jump. */
static void *read_rows(void *arg) {
    hs__png_rows *r = arg;
    png_structp png = r->png;
    const png_uint_32 w = r->c.w, h = r->c.h;
    if (setjmp(png_jmpbuf(png))) {
        publish(r, r->rows_done, 1, 1);
        return NULL;
    }
    if (r->interlaced) { /* rows are final only after the last pass */
        png_read_image(png, r->c.rows);
        if (r->c.kind == 16) to_native_u16(r->c.pixels, (size_t)w * h);
        publish(r, (int)h, 0, 0);
    } else {
        png_uint_32 y0 = 0;
        for (png_uint_32 y = 0; y < h; y++) {
            png_read_row(png, r->c.rows[y], NULL);
            if (y + 1 == h || (y + 1) % PUBLISH_ROWS == 0) {
                if (r->c.kind == 16) to_native_u16(r->c.rows[y0], (size_t)w * (y + 1 - y0));
                y0 = y + 1;
                publish(r, (int)(y + 1), 0, 0);
            }
        }
    }
    png_read_end(png, NULL);
    publish(r, (int)h, 1, 0);
    return NULL;
}

static hs_status read_header(hs__png_rows *r);

static void rows_free(hs__png_rows *r) {
    if (r->png) png_destroy_read_struct(&r->png, &r->info, NULL);
    free(r->c.rows);
    pthread_mutex_destroy(&r->mu);
    pthread_cond_destroy(&r->cv);
    free(r);
}

/* kind 16: depth (uint16 out), kind 8: mask (uint8 out). threaded: decode
 * the rows on a worker (if one can be started), else here, before return. */
static hs_status start(const void *data, size_t size, const char *name_arg, int want_w, int want_h,
                       int kind, int threaded, hs__png_rows **out) {
    *out = NULL;
    const char *const name = name_arg ? name_arg : "(png)";
    if (!data || size < 8 || png_sig_cmp((png_const_bytep)data, 0, 8) != 0)
        return hs__error(HS_ERR_FORMAT, "%s: not a PNG file (bad signature)", name);
    if (size > HS__SCAN_MAX_PNG_BYTES)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %zu bytes is larger than the PNG limit", name, size);

    /* The first chunk must be IHDR; its declared size is checked here so
     * that the message is clear (libpng's user limits would also stop it). */
    const unsigned char *b = data;
    if (size >= 24 && memcmp(b + 12, "IHDR", 4) == 0) {
        uint32_t dw = (uint32_t)b[16] << 24 | (uint32_t)b[17] << 16 | (uint32_t)b[18] << 8 | b[19];
        uint32_t dh = (uint32_t)b[20] << 24 | (uint32_t)b[21] << 16 | (uint32_t)b[22] << 8 | b[23];
        if (dw > HS__SCAN_MAX_DIM || dh > HS__SCAN_MAX_DIM)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: image declares %ux%u pixels (at most %d per side)",
                             name, (unsigned)dw, (unsigned)dh, HS__SCAN_MAX_DIM);
    }
    hs__png_rows *r = calloc(1, sizeof *r);
    if (!r) return hs__error(HS_ERR_NO_MEMORY, "%s: out of memory", name);
    pthread_mutex_init(&r->mu, NULL);
    pthread_cond_init(&r->cv, NULL);
    r->c.data = data;
    r->c.size = size;
    r->c.name = name;
    r->c.want_w = want_w;
    r->c.want_h = want_h;
    r->c.kind = kind;
    hs_status st = read_header(r);
    if (st != HS_OK) {
        rows_free(r);
        return st;
    }
    r->threaded = threaded && pthread_create(&r->thread, NULL, read_rows, r) == 0;
    if (!r->threaded) read_rows(r);
    *out = r;
    return HS_OK;
}

/* The header, through libpng: everything it needs is in *r, so nothing
 * local is live across the setjmp except the libpng structs (never modified
 * after it). On success the structs stay in *r for the rows. */
static hs_status read_header(hs__png_rows *r) {
    png_ctx *c = &r->c;
    const char *name = c->name;
    const int want_w = c->want_w, want_h = c->want_h, kind = c->kind;
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, c, on_error, on_warning);
    if (!png) return hs__error(HS_ERR_NO_MEMORY, "%s: libpng could not start", name);
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_read_struct(&png, NULL, NULL);
        return hs__error(HS_ERR_NO_MEMORY, "%s: libpng could not start", name);
    }
    /* status decided outside libpng (wrong type, size): set before jumping */
    volatile hs_status st = HS_ERR_FORMAT;
    if (setjmp(png_jmpbuf(png))) {
        hs_status s = st;
        png_destroy_read_struct(&png, &info, NULL);
        free(c->pixels);
        free(c->rows);
        c->pixels = NULL;
        c->rows = NULL;
        if (!c->recorded) return hs__error(s, "%s: %s", c->name, c->msg);
        return s; /* message already recorded */
    }
    png_set_user_limits(png, HS__SCAN_MAX_DIM, HS__SCAN_MAX_DIM);
    png_set_chunk_malloc_max(png, 8u << 20);
    png_set_chunk_cache_max(png, 1000);
    png_set_read_fn(png, c, on_read);
    /* zlib's Adler-32 over the inflated stream is not checked: every IDAT
     * chunk's CRC-32 (checked by libpng) already covers the same bytes, and
     * the check costs ~10 % of a depth frame's decode. */
    png_set_option(png, PNG_IGNORE_ADLER32, PNG_OPTION_ON);
    png_read_info(png, info);

    png_uint_32 w = 0, h = 0;
    int bit_depth = 0, ct = 0, interlace = 0;
    png_get_IHDR(png, info, &w, &h, &bit_depth, &ct, &interlace, NULL, NULL);
    if (w < 1 || h < 1 || w > HS__SCAN_MAX_DIM || h > HS__SCAN_MAX_DIM) {
        st = hs__error(HS_ERR_OUT_OF_RANGE, "%s: image is %ux%u (at most %d per side)", name,
                       (unsigned)w, (unsigned)h, HS__SCAN_MAX_DIM);
        c->recorded = 1;
        png_longjmp(png, 1);
    }
    if (kind == 16 && (ct != PNG_COLOR_TYPE_GRAY || bit_depth != 16)) {
        st = hs__error(HS_ERR_UNSUPPORTED,
                       "%s: depth image is %d-bit %s (colour type %d); it must be 16-bit greyscale",
                       name, bit_depth, colour_name(ct), ct);
        c->recorded = 1;
        png_longjmp(png, 1);
    }
    if (kind == 8 && (ct != PNG_COLOR_TYPE_GRAY || bit_depth > 8)) {
        st = hs__error(HS_ERR_UNSUPPORTED,
                       "%s: mask is %d-bit %s (colour type %d); it must be 8-bit greyscale", name,
                       bit_depth, colour_name(ct), ct);
        c->recorded = 1;
        png_longjmp(png, 1);
    }
    if ((want_w > 0 && (int)w != want_w) || (want_h > 0 && (int)h != want_h)) {
        st = hs__error(HS_ERR_FORMAT, "%s: image is %ux%u but intrinsics give %dx%d", name,
                       (unsigned)w, (unsigned)h, want_w, want_h);
        c->recorded = 1;
        png_longjmp(png, 1);
    }
    if (kind == 8 && bit_depth < 8) {
        png_set_expand_gray_1_2_4_to_8(png);
    }
    r->interlaced = interlace != PNG_INTERLACE_NONE;
    if (r->interlaced) png_set_interlace_handling(png);
    png_read_update_info(png, info);
    size_t bpp = kind == 16 ? 2 : 1;
    if (png_get_rowbytes(png, info) != (size_t)w * bpp) {
        snprintf(c->msg, sizeof c->msg, "unexpected row size %zu", (size_t)png_get_rowbytes(png, info));
        png_longjmp(png, 1);
    }
    c->pixels = kind == 16 ? hs__scratch_take((size_t)w * h * bpp) : malloc((size_t)w * h * bpp);
    c->rows = malloc(sizeof(png_bytep) * h);
    if (!c->pixels || !c->rows) {
        st = HS_ERR_NO_MEMORY;
        snprintf(c->msg, sizeof c->msg, "out of memory for a %ux%u image", (unsigned)w, (unsigned)h);
        png_longjmp(png, 1);
    }
    for (png_uint_32 y = 0; y < h; y++) c->rows[y] = (png_bytep)c->pixels + (size_t)y * w * bpp;
    c->w = w;
    c->h = h;
    r->png = png;
    r->info = info;
    return HS_OK;
}

int hs__png_rows_wait(hs__png_rows *r, int rows) {
    pthread_mutex_lock(&r->mu);
    while (r->rows_done < rows && !r->finished) {
        r->need = rows;
        pthread_cond_wait(&r->cv, &r->mu);
    }
    r->need = 0;
    int got = r->rows_done >= rows && !r->failed ? r->rows_done : 0;
    pthread_mutex_unlock(&r->mu);
    return got;
}

hs_status hs__png_depth_start(const void *data, size_t size, const char *name, int want_w,
                              int want_h, int threaded, hs__png_rows **out, const uint16_t **pixels,
                              int *w, int *h) {
    HS_TRY(start(data, size, name, want_w, want_h, 16, threaded, out));
    *pixels = (*out)->c.pixels;
    *w = (int)(*out)->c.w;
    *h = (int)(*out)->c.h;
    return HS_OK;
}

hs_status hs__png_finish(hs__png_rows *r, void **pixels) {
    if (pixels) *pixels = NULL;
    if (!r) return HS_OK;
    if (r->threaded) pthread_join(r->thread, NULL);
    hs_status st = HS_OK;
    if (r->failed) st = hs__error(HS_ERR_FORMAT, "%s: %s", r->c.name, r->c.msg);
    if (pixels && st == HS_OK) *pixels = r->c.pixels;
    else free(r->c.pixels);
    rows_free(r);
    return st;
}

hs_status hs__png_decode_depth(const void *data, size_t size, const char *name, int want_w,
                               int want_h, uint16_t **out, int *w, int *h) {
    hs__png_rows *r = NULL;
    HS_TRY(start(data, size, name, want_w, want_h, 16, 0, &r));
    if (w) *w = (int)r->c.w;
    if (h) *h = (int)r->c.h;
    void *p = NULL;
    HS_TRY(hs__png_finish(r, &p));
    *out = p;
    return HS_OK;
}

hs_status hs__png_decode_mask(const void *data, size_t size, const char *name, int want_w,
                              int want_h, uint8_t **out) {
    hs__png_rows *r = NULL;
    HS_TRY(start(data, size, name, want_w, want_h, 8, 0, &r));
    void *p = NULL;
    HS_TRY(hs__png_finish(r, &p));
    *out = p;
    return HS_OK;
}
