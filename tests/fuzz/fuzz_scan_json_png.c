/*
 * fuzz_scan_json_png.c — libFuzzer target for the scan sidecar + depth PNG
 * (+ mask) path. Input layout: JSON text, a NUL byte, depth PNG bytes, and
 * optionally another NUL-free marker "\0MASK\0" followed by mask PNG bytes.
 * Without a NUL the whole input is the JSON. Also feeds the whole input to
 * the PNG decoders directly.
 */
#include "scan.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    /* direct decoders */
    uint16_t *d = NULL;
    uint8_t *m = NULL;
    int w, h;
    if (hs__png_decode_depth(data, size, "fuzz.png", 0, 0, &d, &w, &h) == HS_OK) free(d);
    if (hs__png_decode_mask(data, size, "fuzz_mask.png", 0, 0, &m) == HS_OK) free(m);

    const uint8_t *nul = memchr(data, 0, size);
    size_t jn = nul ? (size_t)(nul - data) : size;
    const uint8_t *png = nul ? nul + 1 : NULL;
    size_t pn = nul ? size - jn - 1 : 0;
    const uint8_t *mask = NULL;
    size_t mn = 0;
    for (size_t i = 0; png && i + 6 <= pn; i++)
        if (memcmp(png + i, "\0MASK\0", 6) == 0) {
            mask = png + i + 6;
            mn = pn - i - 6;
            pn = i;
            break;
        }
    hs_scan_options opt;
    memset(&opt, 0, sizeof opt);
    opt.size = sizeof opt;
    opt.max_points = 64;
    hs_scan *s = NULL;
    if (hs__scan_load_memory((const char *)data, jn, png, pn, mask, mn, &opt, &s) == HS_OK) {
        size_t n = hs_scan_num_points(s);
        double *p = malloc(sizeof(double) * 3 * (n ? n : 1));
        hs_scan_get_points(s, p, 3 * n, p, 3 * n);
        free(p);
        hs_scan_destroy(s);
    }
    return 0;
}
