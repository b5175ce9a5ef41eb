/*
 * fuzz_ply.c — libFuzzer target for the PLY parser and the point-cloud
 * preprocessing behind it.
 */
#include "preprocess.h"
#include "scan.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    hs__cloud c;
    if (hs__scan_parse_ply_memory(data, size, "fuzz.ply", &c) != HS_OK) return 0;
    hs__pp_params pp;
    hs__pp_params_from_options(NULL, &pp);
    pp.max_points = 64;
    hs__cloud out;
    if (hs__preprocess_cloud(&c, NULL, NULL, &pp, "fuzz.ply", &out) == HS_OK) hs__cloud_free(&out);
    hs__cloud_free(&c);
    return 0;
}
