/*
 * fuzz_hsm.c — libFuzzer target for the .hsm model loader.
 *
 * Each input is loaded twice: as it is (which almost always stops at the
 * checksum), and with its checksum field recomputed, so that mutations reach
 * the section table, the counts and hs__model_create's content checks. A
 * model that loads is saved again, and the saved bytes must load and re-save
 * byte for byte (save -> load -> save is the identity); any difference
 * aborts, which libFuzzer reports as a crash.
 */
#include "model_file.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void roundtrip(hs_model *m) {
    size_t n = 0, n2 = 0;
    if (hs_model_save_memory(m, NULL, 0, &n) != HS_OK) abort(); /* a loaded model is always savable */
    uint8_t *a = malloc(n), *b = malloc(n);
    if (!a || !b) abort();
    if (hs_model_save_memory(m, a, n, &n2) != HS_OK || n2 != n) abort();
    hs_model *l = NULL;
    if (hs_model_load_memory(a, n, &l) != HS_OK) {
        fprintf(stderr, "re-load failed: %s\n", hs_last_error());
        abort();
    }
    if (hs_model_save_memory(l, b, n, &n2) != HS_OK || n2 != n || memcmp(a, b, n) != 0) abort();
    if (hs_model_num_vertices(l) != hs_model_num_vertices(m) || hs_model_num_components(l) != hs_model_num_components(m))
        abort();
    hs_model_destroy(l);
    free(a);
    free(b);
}

static void try_load(const uint8_t *data, size_t size) {
    hs_model *m = NULL;
    hs_status st = hs_model_load_memory(data, size, &m);
    if (st == HS_OK) {
        roundtrip(m);
        hs_model_destroy(m);
    } else if (m != NULL || hs_last_error()[0] == '\0') {
        abort(); /* failure must leave *out alone and say why */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    try_load(data, size);
    if (size >= HS__HSM_HEADER_SIZE) {
        uint8_t *copy = malloc(size);
        if (!copy) return 0;
        memcpy(copy, data, size);
        hs__put_le64(copy + HS__HSM_OFF_CHECKSUM, hs__hsm_checksum(copy, size));
        try_load(copy, size);
        free(copy);
    }
    return 0;
}
