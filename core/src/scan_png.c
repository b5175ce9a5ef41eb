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
 */
#include "scan.h"
#include "scratch.h"

#include <png.h>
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

static hs_status decode_png(png_ctx *c);

/* PNG samples are big-endian. One pass over the whole image (vectorized by
 * the compiler) is ~4x cheaper than libpng's per-row png_set_swap. */
static void to_native_u16(void *pixels, size_t n) {
    const uint16_t probe = 1;
    unsigned char first;
    memcpy(&first, &probe, 1);
    if (first != 1) return; /* big-endian host */
    uint16_t *p = pixels;
    for (size_t i = 0; i < n; i++) p[i] = (uint16_t)(p[i] >> 8 | p[i] << 8);
}

/* kind 16: depth (uint16 out), kind 8: mask (uint8 out). */
static hs_status decode(const void *data, size_t size, const char *name_arg, int want_w,
                        int want_h, int kind, void **out, int *ow, int *oh) {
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
    png_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    ctx.data = data;
    ctx.size = size;
    ctx.name = name;
    ctx.want_w = want_w;
    ctx.want_h = want_h;
    ctx.kind = kind;
    HS_TRY(decode_png(&ctx));
    *out = ctx.pixels;
    if (ow) *ow = (int)ctx.w;
    if (oh) *oh = (int)ctx.h;
    return HS_OK;
}

/* The libpng part: everything it needs is in *c, so nothing local is live
 * across the setjmp except the libpng structs (never modified after it). */
static hs_status decode_png(png_ctx *c) {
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
    if (interlace != PNG_INTERLACE_NONE) png_set_interlace_handling(png);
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
    png_read_image(png, c->rows);
    png_read_end(png, NULL);
    if (kind == 16) to_native_u16(c->pixels, (size_t)w * h);

    png_destroy_read_struct(&png, &info, NULL);
    free(c->rows);
    c->rows = NULL;
    c->w = w;
    c->h = h;
    return HS_OK;
}

hs_status hs__png_decode_depth(const void *data, size_t size, const char *name, int want_w,
                               int want_h, uint16_t **out, int *w, int *h) {
    void *p = NULL;
    HS_TRY(decode(data, size, name, want_w, want_h, 16, &p, w, h));
    *out = p;
    return HS_OK;
}

hs_status hs__png_decode_mask(const void *data, size_t size, const char *name, int want_w,
                              int want_h, uint8_t **out) {
    void *p = NULL;
    HS_TRY(decode(data, size, name, want_w, want_h, 8, &p, NULL, NULL));
    *out = p;
    return HS_OK;
}
