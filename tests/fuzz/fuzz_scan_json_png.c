/*
 * fuzz_scan_json_png.c — libFuzzer target for the scan sidecar + depth PNG
 * (+ mask) path. Input layout: JSON text, a NUL byte, depth PNG bytes, and
 * optionally another NUL-free marker "\0MASK\0" followed by mask PNG bytes.
 * Without a NUL the whole input is the JSON. Also feeds the whole input to
 * the PNG decoders directly, and loads every input twice, decoding the
 * rows on the calling thread and on a worker: a difference aborts.
 */
#include "scan.h"

#include <stdio.h>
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
    /* Differential: decoded on this thread, then with the rows decoded on a
     * worker while preprocessing runs. Both must give the same status, the
     * same message and the same points, bit for bit. */
    hs_status st[2];
    char msg[2][512];
    size_t n[2] = {0, 0};
    double *pts[2] = {NULL, NULL};
    for (int pass = 0; pass < 2; pass++) {
        hs__scan_threaded = pass ? 2 : 0;
        hs_scan *s = NULL;
        st[pass] = hs__scan_load_memory((const char *)data, jn, png, pn, mask, mn, &opt, &s);
        snprintf(msg[pass], sizeof msg[pass], "%s", st[pass] == HS_OK ? "" : hs_last_error());
        if (st[pass] == HS_OK) {
            n[pass] = hs_scan_num_points(s);
            pts[pass] = malloc(sizeof(double) * 6 * (n[pass] ? n[pass] : 1));
            hs_scan_get_points(s, pts[pass], 3 * n[pass], pts[pass] + 3 * n[pass], 3 * n[pass]);
            hs_scan_destroy(s);
        }
    }
    hs__scan_threaded = 1;
    if (st[0] != st[1] || strcmp(msg[0], msg[1]) != 0 || n[0] != n[1] ||
        (n[0] && memcmp(pts[0], pts[1], sizeof(double) * 6 * n[0]) != 0)) {
        fprintf(stderr, "threaded load differs: status %d \"%s\" (%zu points) vs %d \"%s\" (%zu points)\n",
                (int)st[0], msg[0], n[0], (int)st[1], msg[1], n[1]);
        abort();
    }
    free(pts[0]);
    free(pts[1]);
    return 0;
}
