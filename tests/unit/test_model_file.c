/*
 * test_model_file.c — the .hsm model file: round trips (template and a K = 3
 * model with beta sigma and metadata, memory and file), byte-identical
 * re-saving, posing after a round trip, every malformed input the loader
 * must refuse (header byte flips, every truncation, checksum, absurd counts
 * with a valid checksum, section table damage, invalid content), unknown
 * sections, newer versions, and atomic saving.
 */
#define _POSIX_C_SOURCE 200809L

#include "model_file.h"
#include "pose.h"
#include "test_models.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- helpers ------------------------------------------------------------- */

static hs_model *g_template, *g_k3;
static char g_dir[64];

/* A K = 3 synthetic model with beta sigma, a pose prior and metadata. */
static hs_model *make_k3(void) {
    hs_model *base = NULL;
    if (tm_make_synthetic(3, 12345, &base) != HS_OK) return NULL;
    double sigma[3] = {0, 0.75, 0.125};
    enum { FR = 40 };
    double th[FR * HS__MAX_DOFS], mean[HS__MAX_DOFS], cov[HS__MAX_DOFS * HS__MAX_DOFS];
    tu_rng rng = {99};
    for (int f = 0; f < FR; f++) tm_random_pose(base, &rng, th + (size_t)f * base->ndof);
    hs__pose_prior_from_poses(th, FR, base->ndof, mean, cov);
    hs__model_parts p = {.nv = base->nv, .nf = base->nf, .K = base->K, .ndof = base->ndof, .faces = base->faces,
                         .basis_v = base->basis_v, .basis_l = base->basis_l, .skin_j = base->skin_j,
                         .skin_w = base->skin_w, .dofs = base->dofs, .beta_sigma = sigma,
                         .metadata = "{\"subjects\": 12, \"frames\": [1, 2], \"note\": \"caf\\u00e9\"}",
                         .frames = base->frames, .pose_n = base->ndof - 6, .pose_mean = mean, .pose_cov = cov};
    hs_model *m = NULL;
    hs_status st = hs__model_create(&p, &m);
    hs_model_destroy(base);
    return st == HS_OK ? m : NULL;
}

static uint8_t *save_mem(const hs_model *m, size_t *n) {
    *n = 0;
    if (hs_model_save_memory(m, NULL, 0, n) != HS_OK) return NULL;
    uint8_t *b = malloc(*n);
    size_t n2 = 0;
    if (!b || hs_model_save_memory(m, b, *n, &n2) != HS_OK || n2 != *n) { free(b); return NULL; }
    return b;
}

static void write_file(const char *path, const void *data, size_t n) {
    FILE *f = fopen(path, "wb");
    if (!f) return;
    fwrite(data, 1, n, f);
    fclose(f);
}

static bool bits_equal(const double *a, const double *b, size_t n) { return memcmp(a, b, n * sizeof(double)) == 0; }

/* Field-by-field equality; each difference is a failed check. */
static void check_models_equal(const hs_model *a, const hs_model *b) {
    CHECK(a && b);
    if (!a || !b) return;
    CHECK(a->nv == b->nv && a->nf == b->nf && a->K == b->K && a->ndof == b->ndof);
    if (a->nv != b->nv || a->nf != b->nf || a->K != b->K || a->ndof != b->ndof) return;
    CHECK(memcmp(a->faces, b->faces, sizeof(int32_t) * 3 * (size_t)a->nf) == 0);
    CHECK(bits_equal(a->basis_v, b->basis_v, (size_t)a->K * 3 * a->nv));
    CHECK(bits_equal(a->basis_l, b->basis_l, (size_t)a->K * 75));
    CHECK(memcmp(a->skin_j, b->skin_j, sizeof(int32_t) * 4 * (size_t)a->nv) == 0);
    CHECK(bits_equal(a->skin_w, b->skin_w, 4 * (size_t)a->nv));
    CHECK(bits_equal(a->frames, b->frames, 9 * HS_NUM_JOINTS));
    CHECK(bits_equal(a->beta_sigma, b->beta_sigma, (size_t)a->K));
    for (int d = 0; d < a->ndof; d++) {
        const hs__dof *p = &a->dofs[d], *q = &b->dofs[d];
        CHECKF(!strcmp(p->name, q->name) && p->joint == q->joint && p->kind == q->kind && p->axis == q->axis &&
                   p->sign == q->sign && bits_equal(&p->lower, &q->lower, 1) && bits_equal(&p->upper, &q->upper, 1),
               "DOF %d differs", d);
    }
    CHECK(!strcmp(hs_model_metadata(a), hs_model_metadata(b)));
    CHECK(a->pose_n == b->pose_n);
    if (a->pose_n == b->pose_n && a->pose_n) {
        const size_t n = (size_t)a->pose_n;
        CHECK(bits_equal(a->pose_mean, b->pose_mean, n));
        CHECK(bits_equal(a->pose_cov, b->pose_cov, n * n));
        CHECK(bits_equal(a->pose_whiten, b->pose_whiten, n * n));
    }
}

/* Locates a section in a saved file; returns its table entry offset. */
static size_t find_section(const uint8_t *b, const char *tag, uint64_t *off, uint64_t *size) {
    uint32_t count = hs__le32(b + HS__HSM_OFF_COUNT);
    for (uint32_t i = 0; i < count; i++) {
        const uint8_t *e = b + HS__HSM_HEADER_SIZE + HS__HSM_ENTRY_SIZE * i;
        if (!memcmp(e, tag, 4)) {
            if (off) *off = hs__le64(e + 8);
            if (size) *size = hs__le64(e + 16);
            return (size_t)(e - b);
        }
    }
    return 0;
}

static void reseal(uint8_t *b, size_t n) { hs__put_le64(b + HS__HSM_OFF_CHECKSUM, hs__hsm_checksum(b, n)); }

/* Loads a mutated copy: must fail with `want` and a message holding `needle`. */
static int expect_fail(const uint8_t *b, size_t n, hs_status want, const char *needle, int line) {
    hs_model *m = NULL;
    hs_status st = hs_model_load_memory(b, n, &m);
    int ok = st == want && hs_last_error()[0] && (!needle || strstr(hs_last_error(), needle)) && m == NULL;
    if (!ok) {
        fprintf(stderr, "  FAIL line %d: got %s \"%s\", want %s containing \"%s\"\n", line, hs_status_str(st),
                hs_last_error(), hs_status_str(want), needle ? needle : "");
        tu_checks_failed_in_test++;
    }
    hs_model_destroy(m);
    return ok;
}
#define EXPECT_FAIL(b, n, want, needle) expect_fail(b, n, want, needle, __LINE__)

/* A copy of the K = 3 file with one u32 / u64 / byte patched and the
 * checksum recomputed, expected to fail. */
typedef enum { P32, P64, P8 } patch_kind;
static void patched(const uint8_t *orig, size_t n, size_t at, patch_kind kind, uint64_t v, hs_status want,
                    const char *needle, int line) {
    uint8_t *b = malloc(n);
    memcpy(b, orig, n);
    if (kind == P32) hs__put_le32(b + at, (uint32_t)v);
    else if (kind == P64) hs__put_le64(b + at, v);
    else b[at] = (uint8_t)v;
    reseal(b, n);
    expect_fail(b, n, want, needle, line);
    free(b);
}
#define PATCHED(at, kind, v, want, needle) patched(orig, n, at, kind, v, want, needle, __LINE__)

static void pose_both(const hs_model *a, const hs_model *b) {
    tu_rng rng = {99};
    double theta[HS__MAX_DOFS], beta[HS__MAX_COMPONENTS];
    tm_random_pose(a, &rng, theta);
    for (int k = 0; k < a->K; k++) beta[k] = k == 0 ? 1.0 : 0.7 * (tu_uniform(&rng) - 0.5);
    size_t nv3 = 3 * (size_t)a->nv;
    double *va = calloc(nv3, sizeof(double)), *vb = calloc(nv3, sizeof(double)), ja[75], jb[75];
    CHECK_OK(hs_model_pose(a, beta, (size_t)a->K, theta, (size_t)a->ndof, va, nv3, ja, 75));
    CHECK_OK(hs_model_pose(b, beta, (size_t)b->K, theta, (size_t)b->ndof, vb, nv3, jb, 75));
    CHECK(memcmp(va, vb, nv3 * sizeof(double)) == 0);
    CHECK(memcmp(ja, jb, sizeof ja) == 0);
    free(va);
    free(vb);
}

/* ---- round trips --------------------------------------------------------- */

static void roundtrip_memory(const hs_model *m) {
    size_t n = 0, n2 = 0;
    uint8_t *b = save_mem(m, &n);
    CHECK(b != NULL);
    if (!b) return;
    CHECK(!memcmp(b, "HSMODEL\0", 8) && n % 1 == 0 && hs__le64(b + HS__HSM_OFF_SIZE) == n);
    hs_model *l = NULL;
    CHECK_OK(hs_model_load_memory(b, n, &l));
    check_models_equal(m, l);
    uint8_t *b2 = save_mem(l, &n2);
    CHECK(b2 && n2 == n && !memcmp(b, b2, n));
    if (l) pose_both(m, l);
    hs_model_destroy(l);
    free(b);
    free(b2);
}

static void test_roundtrip_template_memory(void) { roundtrip_memory(g_template); }
static void test_roundtrip_k3_memory(void) {
    CHECK(g_k3->K == 3 && strstr(hs_model_metadata(g_k3), "subjects"));
    roundtrip_memory(g_k3);
    double s[3] = {-1, -1, -1};
    CHECK_OK(hs_model_get_beta_sigma(g_k3, s, 3));
    CHECK(s[0] == 0 && s[1] == 0.75 && s[2] == 0.125);
}

static void roundtrip_file(const hs_model *m, const char *name) {
    char p1[128], p2[128];
    snprintf(p1, sizeof p1, "%s/%s_1.hsm", g_dir, name);
    snprintf(p2, sizeof p2, "%s/%s_2.hsm", g_dir, name);
    CHECK_OK(hs_model_save(m, p1));
    hs_model *l = NULL;
    CHECK_OK(hs_model_load(p1, &l));
    check_models_equal(m, l);
    CHECK_OK(hs_model_save(l, p2));
    size_t n1, n2, nm;
    uint8_t *b1 = tu_read_file(p1, &n1), *b2 = tu_read_file(p2, &n2), *bm = save_mem(m, &nm);
    CHECK(b1 && b2 && bm && n1 == n2 && n1 == nm && !memcmp(b1, b2, n1) && !memcmp(b1, bm, n1));
    if (l) pose_both(m, l);
    hs_model_destroy(l);
    free(b1); free(b2); free(bm);
}

static void test_roundtrip_template_file(void) { roundtrip_file(g_template, "template"); }
static void test_roundtrip_k3_file(void) { roundtrip_file(g_k3, "k3"); }

/* Infinite limits (the global DOFs) and -0.0 survive bit for bit. */
static void test_special_values(void) {
    CHECK(isinf(g_template->dofs[0].lower) && g_template->dofs[0].lower < 0 && isinf(g_template->dofs[0].upper));
    size_t n;
    uint8_t *b = save_mem(g_template, &n);
    hs_model *l = NULL;
    CHECK_OK(hs_model_load_memory(b, n, &l));
    if (l) {
        CHECK(l->dofs[0].lower == -HUGE_VAL && l->dofs[5].upper == HUGE_VAL);
        const char *name;
        int j;
        double lo, hi;
        CHECK_OK(hs_model_get_pose_dof(l, 3, &name, &j, &lo, &hi));
        CHECK(!strcmp(name, "rotation.x") && j == -1 && lo == -HUGE_VAL && hi == HUGE_VAL);
    }
    hs_model_destroy(l);
    free(b);
}

/* ---- malformed input ---------------------------------------------------- */

static void test_every_truncation(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    int bad = 0;
    for (size_t len = 0; len < n; len++) {
        uint8_t *b = malloc(len ? len : 1); /* exact size, so ASan sees any overread */
        memcpy(b, orig, len);
        hs_model *m = NULL;
        hs_status st = hs_model_load_memory(b, len, &m);
        if (st != HS_ERR_FORMAT || !hs_last_error()[0] || m) {
            if (bad++ < 5) fprintf(stderr, "  length %zu: %s \"%s\"\n", len, hs_status_str(st), hs_last_error());
        }
        hs_model_destroy(m);
        free(b);
    }
    CHECKF(bad == 0, "%d truncations not refused as malformed", bad);
    EXPECT_FAIL(orig, 20, HS_ERR_FORMAT, "truncated");
    EXPECT_FAIL(orig, n - 1, HS_ERR_FORMAT, "truncated");
    EXPECT_FAIL(orig, 0, HS_ERR_FORMAT, "truncated");
    hs_model *m = NULL;
    CHECK_ERR(hs_model_load_memory(NULL, 0, &m), HS_ERR_FORMAT);
    free(orig);
}

static void test_header_byte_flips(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    static const uint8_t masks[] = {0x01, 0x10, 0x80, 0xff};
    int bad = 0;
    /* every byte of the header and the section table, every 61st byte after */
    for (size_t i = 0; i < n; i += i < 512 ? 1 : 61)
        for (size_t k = 0; k < sizeof masks; k++) {
            uint8_t *b = malloc(n);
            memcpy(b, orig, n);
            b[i] ^= masks[k];
            hs_model *m = NULL;
            hs_status st = hs_model_load_memory(b, n, &m);
            if (st == HS_OK || !hs_last_error()[0] || m) {
                if (bad++ < 5) fprintf(stderr, "  flip byte %zu ^ 0x%02x loaded\n", i, masks[k]);
            }
            hs_model_destroy(m);
            free(b);
        }
    CHECKF(bad == 0, "%d byte flips were not refused", bad);
    free(orig);
}

static void test_header_fields(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n), *b = malloc(n + 1);
    memcpy(b, orig, n);
    b[0] = 'X';
    EXPECT_FAIL(b, n, HS_ERR_FORMAT, "not a handshape model");
    EXPECT_FAIL((const uint8_t *)"PK\3\4 this is a zip", 19, HS_ERR_FORMAT, "not a handshape model");
    /* a newer version is refused before its checksum is looked at */
    memcpy(b, orig, n);
    hs__put_le32(b + HS__HSM_OFF_FORMAT, 2);
    EXPECT_FAIL(b, n, HS_ERR_UNSUPPORTED, "model format version 2; this library reads up to 1");
    hs__put_le32(b + HS__HSM_OFF_FORMAT, 0);
    EXPECT_FAIL(b, n, HS_ERR_FORMAT, "version 0");
    /* checksum */
    memcpy(b, orig, n);
    b[n / 2] ^= 0x04;
    EXPECT_FAIL(b, n, HS_ERR_FORMAT, "corrupt");
    memcpy(b, orig, n);
    b[HS__HSM_OFF_CHECKSUM + 3] ^= 0x40;
    EXPECT_FAIL(b, n, HS_ERR_FORMAT, "corrupt");
    memcpy(b, orig, n);
    b[HS__HSM_OFF_WRITER] ^= 0x01; /* even the writer's version is covered */
    EXPECT_FAIL(b, n, HS_ERR_FORMAT, "corrupt");
    /* trailing data */
    memcpy(b, orig, n);
    b[n] = 0;
    EXPECT_FAIL(b, n + 1, HS_ERR_FORMAT, "trailing");
    free(b);
    /* with a valid checksum */
    PATCHED(HS__HSM_OFF_FLAGS, P32, 1, HS_ERR_UNSUPPORTED, "flags");
    PATCHED(HS__HSM_OFF_COUNT, P32, 0, HS_ERR_FORMAT, "section count 0");
    PATCHED(HS__HSM_OFF_COUNT, P32, 65, HS_ERR_FORMAT, "section count 65");
    PATCHED(HS__HSM_OFF_COUNT, P32, 0xffffffffu, HS_ERR_FORMAT, "section count");
    free(orig);
}

static void test_absurd_counts(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    uint64_t topo, basv, basl, skin, fram, dofs, bsig, meta, sz;
    size_t e_topo = find_section(orig, "TOPO", &topo, NULL), e_basv = find_section(orig, "BASV", &basv, NULL);
    size_t e_basl = find_section(orig, "BASL", &basl, NULL), e_bsig = find_section(orig, "BSIG", &bsig, NULL);
    size_t e_meta = find_section(orig, "META", &meta, &sz);
    find_section(orig, "SKIN", &skin, NULL);
    find_section(orig, "FRAM", &fram, NULL);
    find_section(orig, "DOFS", &dofs, NULL);
    CHECK(e_topo && e_basv && e_basl && e_bsig && e_meta);
    /* counts beyond the limits (no allocation happens: ASan would see it) */
    PATCHED(topo, P32, 1000000000u, HS_ERR_OUT_OF_RANGE, "TOPO: vertex count 1000000000");
    PATCHED(topo, P32, HS__MAX_MODEL_VERTICES + 1, HS_ERR_OUT_OF_RANGE, "vertex count 200001");
    PATCHED(topo, P32, 0xffffffffu, HS_ERR_OUT_OF_RANGE, "vertex count");
    PATCHED(topo, P32, 3, HS_ERR_OUT_OF_RANGE, "vertex count 3");
    PATCHED(topo + 4, P32, 0, HS_ERR_OUT_OF_RANGE, "face count 0");
    PATCHED(topo + 4, P32, 0x7fffffffu, HS_ERR_OUT_OF_RANGE, "face count");
    PATCHED(basv, P32, 65, HS_ERR_OUT_OF_RANGE, "component count K = 65");
    PATCHED(basv, P32, 0, HS_ERR_OUT_OF_RANGE, "K = 0");
    PATCHED(dofs, P32, 1000, HS_ERR_OUT_OF_RANGE, "DOF count 1000");
    PATCHED(dofs, P32, 5, HS_ERR_OUT_OF_RANGE, "DOF count 5");
    /* counts within the limits but inconsistent with the sizes / each other */
    PATCHED(topo, P32, 241, HS_ERR_FORMAT, "BASV: vertex count 240 differs");
    PATCHED(topo + 4, P32, 81, HS_ERR_FORMAT, "section TOPO");
    PATCHED(basv, P32, 2, HS_ERR_FORMAT, "BASL: component count 3 differs");
    PATCHED(basv + 4, P32, 241, HS_ERR_FORMAT, "BASV: vertex count 241");
    PATCHED(basl + 4, P32, 24, HS_ERR_FORMAT, "BASL: joint count 24");
    PATCHED(skin, P32, 239, HS_ERR_FORMAT, "SKIN: vertex count 239");
    PATCHED(skin + 4, P32, 8, HS_ERR_FORMAT, "influences");
    PATCHED(fram, P32, 26, HS_ERR_FORMAT, "FRAM");
    PATCHED(dofs + 4, P32, 88, HS_ERR_FORMAT, "record size 88");
    PATCHED(dofs, P32, 40, HS_ERR_FORMAT, "section DOFS");
    PATCHED(bsig, P32, 2, HS_ERR_FORMAT, "BSIG");
    free(orig);
}

static void test_section_table(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    uint64_t off, size, boff;
    size_t e_topo = find_section(orig, "TOPO", NULL, NULL), e_basv = find_section(orig, "BASV", &boff, NULL);
    size_t e_basl = find_section(orig, "BASL", &off, &size), e_bsig = find_section(orig, "BSIG", NULL, NULL);
    size_t e_meta = find_section(orig, "META", NULL, NULL);
    PATCHED(e_basl + 8, P64, n, HS_ERR_FORMAT, "BASL): bytes");
    PATCHED(e_basl + 8, P64, UINT64_MAX - 3, HS_ERR_FORMAT, "outside");
    PATCHED(e_basl + 16, P64, UINT64_MAX, HS_ERR_FORMAT, "outside");
    PATCHED(e_basl + 16, P64, (uint64_t)n, HS_ERR_FORMAT, "outside");
    PATCHED(e_basl + 8, P64, 8, HS_ERR_FORMAT, "outside"); /* inside the header */
    PATCHED(e_basl + 8, P64, boff, HS_ERR_FORMAT, "overlap");
    PATCHED(e_basl + 8, P64, off - 8, HS_ERR_FORMAT, "overlap");
    PATCHED(e_basl + 16, P64, size + 8, HS_ERR_FORMAT, "overlap");
    PATCHED(e_basl + 16, P64, size - 8, HS_ERR_FORMAT, "section BASL: 1800 bytes, but its counts");
    PATCHED(e_basl + 16, P64, 4, HS_ERR_FORMAT, "shorter than its 8-byte header");
    PATCHED(e_bsig, P32, 0x4f504f54u /* "TOPO" */, HS_ERR_FORMAT, "duplicate section TOPO");
    PATCHED(e_topo, P32, 0x58585858u /* "XXXX" */, HS_ERR_FORMAT, "required section TOPO is missing");
    PATCHED(e_basv + 1, P8, 0x07, HS_ERR_FORMAT, "not printable");
    PATCHED(e_basv + 4, P32, 1, HS_ERR_FORMAT, "reserved");
    PATCHED(e_meta + 16, P64, 0x7fffffffffffffffull, HS_ERR_FORMAT, "outside");
    free(orig);
}

static void test_invalid_content(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    uint64_t topo, skin, fram, dofs, basv, bsig, meta, msize;
    find_section(orig, "TOPO", &topo, NULL);
    find_section(orig, "SKIN", &skin, NULL);
    find_section(orig, "FRAM", &fram, NULL);
    find_section(orig, "DOFS", &dofs, NULL);
    find_section(orig, "BASV", &basv, NULL);
    find_section(orig, "BSIG", &bsig, NULL);
    find_section(orig, "META", &meta, &msize);
    int nv = g_k3->nv;
    PATCHED(topo + 8, P32, (uint32_t)nv, HS_ERR_OUT_OF_RANGE, "faces[0][0] = 240");
    PATCHED(topo + 8 + 12 * 5 + 4, P32, 0xffffffffu, HS_ERR_OUT_OF_RANGE, "faces[5][1] = -1");
    PATCHED(topo + 8 + 4, P32, (uint32_t)g_k3->faces[0], HS_ERR_FORMAT, "face 0 repeats a vertex");
    PATCHED(skin + 8 + 4 * 7, P32, 25, HS_ERR_OUT_OF_RANGE, "skin joint of vertex 1 slot 3 is 25");
    double two = 2.0, nan = NAN, inf = HUGE_VAL;
    uint64_t u2, unan, uinf;
    memcpy(&u2, &two, 8);
    memcpy(&unan, &nan, 8);
    memcpy(&uinf, &inf, 8);
    size_t wts = skin + 8 + 16 * (size_t)nv;
    PATCHED(wts, P64, u2, HS_ERR_OUT_OF_RANGE, "skin weight of vertex 0 slot 0 is 2");
    PATCHED(basv + 8 + 8 * 17, P64, unan, HS_ERR_INVALID_ARGUMENT, "basis vertices");
    PATCHED(basv + 8 + 8 * 17, P64, uinf, HS_ERR_INVALID_ARGUMENT, "basis vertices");
    PATCHED(fram + 8 + 8 * 9 * 3, P64, u2, HS_ERR_FORMAT, "frame of joint 3 is not orthonormal");
    PATCHED(bsig + 16, P64, unan, HS_ERR_INVALID_ARGUMENT, "beta sigma");
    double neg = -1;
    uint64_t uneg;
    memcpy(&uneg, &neg, 8);
    PATCHED(bsig + 16, P64, uneg, HS_ERR_OUT_OF_RANGE, "beta sigma[1]");
    size_t rec = dofs + 8 + 80 * 7;
    PATCHED(rec, P8, 0, HS_ERR_FORMAT, "DOF 7 has an empty");
    PATCHED(rec + 47, P8, 'x', HS_ERR_FORMAT, "DOF 7's name field is not zero-padded");
    PATCHED(rec + 64, P64, unan, HS_ERR_FORMAT, "DOF 7");
    PATCHED(rec + 64, P64, uinf, HS_ERR_FORMAT, "DOF 7");
    PATCHED(rec + 48, P32, 0, HS_ERR_FORMAT, "pose DOF 7");          /* joint 0 */
    PATCHED(rec + 56, P32, 3, HS_ERR_FORMAT, "invalid kind/joint/axis"); /* axis 3 */
    PATCHED(rec + 60, P32, 0, HS_ERR_FORMAT, "invalid kind/joint/axis"); /* sign 0 */
    PATCHED(dofs + 8 + 48, P32, 2, HS_ERR_FORMAT, "pose DOF 0");        /* global DOF on a joint */
    PATCHED(meta, P8, '[', HS_ERR_FORMAT, "META: the metadata is not valid JSON");
    PATCHED(meta + 3, P8, 0, HS_ERR_FORMAT, "META: the metadata contains a NUL");
    /* a JSON array (not an object) */
    {
        uint8_t *b = malloc(n);
        memcpy(b, orig, n);
        memset(b + meta, ' ', msize);
        b[meta] = '[';
        b[meta + msize - 1] = ']';
        reseal(b, n);
        EXPECT_FAIL(b, n, HS_ERR_FORMAT, "not a JSON object");
        free(b);
    }
    /* every message from hs__model_create names the source too */
    PATCHED(topo + 8, P32, (uint32_t)nv, HS_ERR_OUT_OF_RANGE, "hs_model_load_memory: memory buffer: invalid content");
    free(orig);
}


/* The pose prior section: its count must match the joint DOFs, its
 * covariance be symmetric and positive definite; a model without one saves
 * an empty POSE section. */
static void test_pose_prior_section(void) {
    CHECK(g_k3->pose_n == g_k3->ndof - 6 && g_template->pose_n == 0);
    /* the whitening inverts the covariance's Cholesky factor: W C W^T = I */
    const int n = g_k3->pose_n;
    double worst = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int a = 0; a < n; a++)
                for (int b = 0; b < n; b++)
                    s += g_k3->pose_whiten[i * n + a] * g_k3->pose_cov[a * n + b] * g_k3->pose_whiten[j * n + b];
            worst = fmax(worst, fabs(s - (i == j)));
        }
    CHECKF(worst < 1e-9, "W C W^T differs from I by %.3g", worst);
    size_t sz;
    uint8_t *orig = save_mem(g_k3, &sz);
    uint64_t off = 0, len = 0;
    CHECK(find_section(orig, "POSE", &off, &len) && len == 8 + 8 * (uint64_t)n + 8 * (uint64_t)n * n);
    uint8_t *b = malloc(sz);
    hs_model *l = NULL;
    /* a count that is not the model's joint DOFs */
    memcpy(b, orig, sz);
    hs__put_le32(b + off, 3);
    reseal(b, sz);
    CHECK_ERR(hs_model_load_memory(b, sz, &l), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "section POSE") != NULL);
    /* an absurd count, refused before any size is computed from it */
    memcpy(b, orig, sz);
    hs__put_le32(b + off, 0xfffffff0u);
    reseal(b, sz);
    CHECK_ERR(hs_model_load_memory(b, sz, &l), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "section POSE: count 4294967280 is more than 64") != NULL);
    /* a negative variance: not positive definite */
    memcpy(b, orig, sz);
    double neg = -1e-3;
    uint64_t u;
    memcpy(&u, &neg, 8);
    hs__put_le64(b + off + 8 + 8 * (uint64_t)n + 8 * (uint64_t)(2 * n + 2), u);
    reseal(b, sz);
    CHECK_ERR(hs_model_load_memory(b, sz, &l), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "not positive definite") != NULL);
    /* an asymmetric covariance */
    memcpy(b, orig, sz);
    double one = 1e-2;
    memcpy(&u, &one, 8);
    hs__put_le64(b + off + 8 + 8 * (uint64_t)n + 8 * (uint64_t)(1 * n + 0), u);
    reseal(b, sz);
    CHECK_ERR(hs_model_load_memory(b, sz, &l), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "not symmetric") != NULL);
    free(b);
    free(orig);
    /* no prior: an empty section */
    orig = save_mem(g_template, &sz);
    CHECK(find_section(orig, "POSE", &off, &len) && len == 8 && hs__le32(orig + off) == 0);
    free(orig);
}

/* A file with one more, unknown section (and BSIG / META renamed to unknown
 * tags) loads, skipping them; re-saving gives the standard file. */
static void test_unknown_sections(void) {
    size_t n;
    uint8_t *orig = save_mem(g_k3, &n);
    const uint32_t ns = hs__le32(orig + HS__HSM_OFF_COUNT);
    size_t table = HS__HSM_HEADER_SIZE + HS__HSM_ENTRY_SIZE * (size_t)ns, m = n + HS__HSM_ENTRY_SIZE + 16;
    uint8_t *b = calloc(1, m);
    memcpy(b, orig, table);
    memcpy(b + table + HS__HSM_ENTRY_SIZE, orig + table, n - table);
    for (uint32_t i = 0; i < ns; i++) {
        uint8_t *e = b + HS__HSM_HEADER_SIZE + HS__HSM_ENTRY_SIZE * i;
        hs__put_le64(e + 8, hs__le64(e + 8) + HS__HSM_ENTRY_SIZE);
    }
    uint8_t *x = b + table;
    memcpy(x, "XTRA", 4);
    hs__put_le64(x + 8, n + HS__HSM_ENTRY_SIZE);
    hs__put_le64(x + 16, 16);
    memcpy(b + n + HS__HSM_ENTRY_SIZE, "future data!!!!!", 16);
    hs__put_le32(b + HS__HSM_OFF_COUNT, ns + 1);
    hs__put_le64(b + HS__HSM_OFF_SIZE, m);
    reseal(b, m);
    hs_model *l = NULL;
    CHECK_OK(hs_model_load_memory(b, m, &l));
    check_models_equal(g_k3, l);
    size_t n2;
    uint8_t *b2 = l ? save_mem(l, &n2) : NULL;
    CHECK(b2 && n2 == n && !memcmp(b2, orig, n));
    hs_model_destroy(l);
    free(b2);
    /* the optional sections, hidden under unknown tags */
    memcpy(b + find_section(b, "BSIG", NULL, NULL), "ZSIG", 4);
    memcpy(b + find_section(b, "META", NULL, NULL), "ZETA", 4);
    reseal(b, m);
    l = NULL;
    CHECK_OK(hs_model_load_memory(b, m, &l));
    if (l) {
        double s[3] = {1, 1, 1};
        CHECK_OK(hs_model_get_beta_sigma(l, s, 3));
        CHECK(s[0] == 0 && s[1] == 0 && s[2] == 0);
        CHECK(!strcmp(hs_model_metadata(l), ""));
        CHECK(bits_equal(l->basis_v, g_k3->basis_v, 3 * 3 * (size_t)g_k3->nv));
    }
    hs_model_destroy(l);
    free(b);
    free(orig);
}

/* ---- files -------------------------------------------------------------- */

static int count_dir_entries(const char *dir) {
    DIR *d = opendir(dir);
    int c = 0;
    if (!d) return -1;
    for (struct dirent *e; (e = readdir(d));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) c++;
    closedir(d);
    return c;
}

static void test_atomic_save(void) {
    char path[400], sub[160];
    snprintf(path, sizeof path, "%s/no/such/folder/m.hsm", g_dir);
    CHECK_ERR(hs_model_save(g_k3, path), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "no/such/folder/m.hsm") && strstr(hs_last_error(), "No such file"));
    /* overwriting a longer file replaces it whole */
    snprintf(sub, sizeof sub, "%s/atomic", g_dir);
    CHECK(mkdir(sub, 0755) == 0);
    snprintf(path, sizeof path, "%s/over.hsm", sub);
    size_t nm;
    uint8_t *bm = save_mem(g_k3, &nm);
    uint8_t *junk = malloc(nm * 3);
    memset(junk, 'j', nm * 3);
    write_file(path, junk, nm * 3);
    CHECK_OK(hs_model_save(g_k3, path));
    size_t nf;
    uint8_t *bf = tu_read_file(path, &nf);
    CHECK(bf && nf == nm && !memcmp(bf, bm, nm));
    free(bf);
    CHECK(count_dir_entries(sub) == 1); /* no temporary left behind */
    /* a failing save (an invalid handle) leaves the old file as it was */
    hs_model fake;
    memset(&fake, 0, sizeof fake);
    CHECK_ERR(hs_model_save(&fake, path), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_save(NULL, path), HS_ERR_INVALID_ARGUMENT);
    bf = tu_read_file(path, &nf);
    CHECK(bf && nf == nm && !memcmp(bf, bm, nm));
    free(bf);
    /* a target that cannot be replaced (a folder): HS_ERR_IO, nothing left over */
    char dirt[400];
    snprintf(dirt, sizeof dirt, "%s/target.hsm", sub);
    CHECK(mkdir(dirt, 0755) == 0);
    snprintf(path, sizeof path, "%s/target.hsm/keep", sub);
    write_file(path, "old", 3);
    CHECK_ERR(hs_model_save(g_k3, dirt), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "target.hsm") != NULL);
    struct stat st;
    CHECK(stat(dirt, &st) == 0 && S_ISDIR(st.st_mode));
    bf = tu_read_file(path, &nf);
    CHECK(bf && nf == 3 && !memcmp(bf, "old", 3));
    free(bf);
    CHECK(count_dir_entries(sub) == 2); /* over.hsm, target.hsm: the temporary was removed */
    remove(path);
    rmdir(dirt);
    /* an unwritable folder (not for root, whom permissions do not stop) */
    snprintf(path, sizeof path, "%s/over.hsm", sub);
    if (geteuid() != 0) {
        CHECK(chmod(sub, 0555) == 0);
        CHECK_ERR(hs_model_save(g_template, path), HS_ERR_IO);
        CHECK(strstr(hs_last_error(), "Permission denied") != NULL);
        chmod(sub, 0755);
        bf = tu_read_file(path, &nf);
        CHECK(bf && nf == nm && !memcmp(bf, bm, nm));
        free(bf);
    } else {
        fprintf(stderr, "  (running as root: the read-only-folder case is skipped)\n");
    }
    remove(path);
    rmdir(sub);
    free(junk);
    free(bm);
}

static void test_load_errors(void) {
    char path[160];
    hs_model *m = NULL;
    snprintf(path, sizeof path, "%s/missing.hsm", g_dir);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "missing.hsm") && strstr(hs_last_error(), "No such file"));
    CHECK_ERR(hs_model_load(g_dir, &m), HS_ERR_IO);
    CHECK_ERR(hs_model_load(NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_load("", &m), HS_ERR_INVALID_ARGUMENT);
    /* file variants of the malformed cases name the path */
    size_t n;
    uint8_t *b = save_mem(g_k3, &n);
    snprintf(path, sizeof path, "%s/short.hsm", g_dir);
    write_file(path, b, n - 1);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "short.hsm") && strstr(hs_last_error(), "truncated"));
    write_file(path, b, 7);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_FORMAT);
    write_file(path, "hello world, this is not a model at all!!", 41);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "not a handshape model") != NULL);
    b[n - 5] ^= 1;
    write_file(path, b, n);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "short.hsm") && strstr(hs_last_error(), "corrupt"));
    b[n - 5] ^= 1;
    hs__put_le32(b + HS__HSM_OFF_FORMAT, 7);
    write_file(path, b, n);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_UNSUPPORTED);
    CHECK(strstr(hs_last_error(), "version 7") != NULL);
    hs__put_le64(b + HS__HSM_OFF_SIZE, (uint64_t)1 << 40); /* declares 1 TiB: refused before allocating */
    hs__put_le32(b + HS__HSM_OFF_FORMAT, 1);
    write_file(path, b, n);
    CHECK_ERR(hs_model_load(path, &m), HS_ERR_FORMAT);
    CHECK(m == NULL);
    remove(path);
    free(b);
}

static void test_api_arguments(void) {
    size_t n = 0;
    uint8_t small[16];
    CHECK_ERR(hs_model_save_memory(g_k3, small, sizeof small, &n), HS_ERR_BUFFER_TOO_SMALL);
    CHECK(n > 1000);
    CHECK_ERR(hs_model_save_memory(g_k3, NULL, 100, &n), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_save_memory(g_k3, small, sizeof small, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_save_memory(NULL, NULL, 0, &n), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_load_memory(small, sizeof small, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_load_memory(NULL, 10, &(hs_model *){NULL}), HS_ERR_INVALID_ARGUMENT);
    double s[3];
    CHECK_ERR(hs_model_get_beta_sigma(g_k3, s, 2), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_get_beta_sigma(g_k3, NULL, 3), HS_ERR_INVALID_ARGUMENT);
    /* the pose prior's accessors */
    const int pn = hs_model_pose_prior_dofs(g_k3);
    CHECK(pn == g_k3->ndof - 6 && hs_model_pose_prior_dofs(g_template) == 0 && hs_model_pose_prior_dofs(NULL) == 0);
    double pm[HS__MAX_DOFS], pc[HS__MAX_DOFS * HS__MAX_DOFS];
    CHECK_OK(hs_model_get_pose_prior(g_k3, pm, (size_t)pn, pc, (size_t)pn * pn));
    CHECK(bits_equal(pm, g_k3->pose_mean, (size_t)pn) && bits_equal(pc, g_k3->pose_cov, (size_t)pn * pn));
    CHECK_OK(hs_model_get_pose_prior(g_k3, NULL, 0, pc, (size_t)pn * pn));
    CHECK_ERR(hs_model_get_pose_prior(g_k3, pm, (size_t)pn - 1, NULL, 0), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_get_pose_prior(g_k3, NULL, 0, pc, (size_t)pn * pn - 1), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_get_pose_prior(g_template, pm, (size_t)pn, NULL, 0), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "no pose prior") != NULL);
    CHECK_ERR(hs_model_get_pose_prior(NULL, pm, (size_t)pn, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_get_beta_sigma(NULL, s, 3), HS_ERR_INVALID_ARGUMENT);
    CHECK(!strcmp(hs_model_metadata(NULL), "") && !strcmp(hs_model_metadata(g_template), ""));
    /* a model whose metadata is not JSON cannot be saved (it could not be loaded) */
    hs__model_parts p = {.nv = g_k3->nv, .nf = g_k3->nf, .K = 1, .ndof = g_k3->ndof, .faces = g_k3->faces,
                         .basis_v = g_k3->basis_v, .basis_l = g_k3->basis_l, .skin_j = g_k3->skin_j,
                         .skin_w = g_k3->skin_w, .dofs = g_k3->dofs, .metadata = "not json"};
    hs_model *bad = NULL;
    CHECK_OK(hs__model_create(&p, &bad));
    CHECK_ERR(hs_model_save_memory(bad, NULL, 0, &n), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "metadata") != NULL);
    hs_model_destroy(bad);
}

static void test_create_from_basis(void) {
    const hs_model *t = g_template;
    size_t nv3 = 3 * (size_t)t->nv;
    double *v = calloc(2 * nv3, sizeof(double)), l[150] = {0}, sigma[2] = {0, 0.5};
    memcpy(v, t->basis_v, nv3 * sizeof(double));
    memcpy(l, t->basis_l, 75 * sizeof(double));
    for (size_t i = 0; i < nv3; i++) v[nv3 + i] = 0.001 * sin((double)i);
    for (int i = 0; i < 75; i++) l[75 + i] = 0.001 * cos((double)i);
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_from_basis(t, 2, v, 2 * nv3, l, 150, sigma, 2, "{\"learned\": true}", &m));
    if (m) {
        CHECK(m->K == 2 && !strcmp(hs_model_metadata(m), "{\"learned\": true}"));
        CHECK(bits_equal(m->frames, t->frames, 9 * HS_NUM_JOINTS)); /* same mean skeleton */
        /* beta = (1, 0) poses exactly as the template */
        double theta[HS__MAX_DOFS] = {0}, b2[2] = {1, 0}, b1[1] = {1};
        tu_rng rng = {5};
        tm_random_pose(t, &rng, theta);
        double *pa = calloc(nv3, sizeof(double)), *pb = calloc(nv3, sizeof(double));
        CHECK_OK(hs_model_pose(t, b1, 1, theta, (size_t)t->ndof, pa, nv3, NULL, 0));
        CHECK_OK(hs_model_pose(m, b2, 2, theta, (size_t)t->ndof, pb, nv3, NULL, 0));
        CHECK(memcmp(pa, pb, nv3 * sizeof(double)) == 0);
        free(pa); free(pb);
        roundtrip_memory(m);
    }
    hs_model_destroy(m);
    m = NULL;
    CHECK_ERR(hs_model_create_from_basis(t, 2, v, nv3, l, 150, NULL, 0, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_create_from_basis(t, 0, v, 0, l, 0, NULL, 0, NULL, &m), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_model_create_from_basis(t, 2, v, 2 * nv3, l, 150, sigma, 1, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_create_from_basis(t, 2, v, 2 * nv3, l, 150, NULL, 0, "[1]", &m), HS_ERR_INVALID_ARGUMENT);
    v[5] = NAN;
    CHECK_ERR(hs_model_create_from_basis(t, 2, v, 2 * nv3, l, 150, NULL, 0, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK(m == NULL);
    free(v);
}

/* Regenerates the fuzz seeds when HS_WRITE_SEEDS names a folder. */
static void write_seeds(void) {
    const char *dir = getenv("HS_WRITE_SEEDS");
    if (!dir) return;
    char path[512];
    snprintf(path, sizeof path, "%s/template.hsm", dir);
    CHECK_OK(hs_model_save(g_template, path));
    snprintf(path, sizeof path, "%s/k3.hsm", dir);
    CHECK_OK(hs_model_save(g_k3, path));
}

int main(void) {
    snprintf(g_dir, sizeof g_dir, "/tmp/hs_model_file_XXXXXX");
    if (!mkdtemp(g_dir)) { perror("mkdtemp"); return 1; }
    if (hs_model_create_template(&g_template) != HS_OK || !(g_k3 = make_k3())) {
        fprintf(stderr, "cannot build the test models: %s\n", hs_last_error());
        return 1;
    }
    RUN(test_roundtrip_template_memory);
    RUN(test_roundtrip_k3_memory);
    RUN(test_roundtrip_template_file);
    RUN(test_roundtrip_k3_file);
    RUN(test_special_values);
    RUN(test_every_truncation);
    RUN(test_header_byte_flips);
    RUN(test_header_fields);
    RUN(test_absurd_counts);
    RUN(test_section_table);
    RUN(test_invalid_content);
    RUN(test_unknown_sections);
    RUN(test_pose_prior_section);
    RUN(test_atomic_save);
    RUN(test_load_errors);
    RUN(test_api_arguments);
    RUN(test_create_from_basis);
    RUN(write_seeds);
    const char *names[] = {"template_1.hsm", "template_2.hsm", "k3_1.hsm", "k3_2.hsm"};
    for (size_t i = 0; i < 4; i++) {
        char p[128];
        snprintf(p, sizeof p, "%s/%s", g_dir, names[i]);
        remove(p);
    }
    CHECKF(count_dir_entries(g_dir) == 0, "files left in %s", g_dir);
    rmdir(g_dir);
    hs_model_destroy(g_template);
    hs_model_destroy(g_k3);
    return test_summary();
}
