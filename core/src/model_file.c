/*
 * model_file.c — the .hsm model file: save (to memory, or atomically to a
 * file), load with full validation, and the model's beta sigma / metadata
 * accessors. The layout is documented byte by byte in docs/formats.md.
 *
 * Loading checks, in this order: magic, format version, the declared size
 * against the bytes present, the section count against the size, the
 * checksum, the flags, every section table entry (tag, bounds, overlaps,
 * duplicates), the presence of the required sections, then each section's
 * counts against the limits of model.h and its exact size. Only then are the
 * arrays decoded (every allocation is bounded by bytes already present), and
 * hs__model_create validates indices, weights, the DOF table and frames.
 */
#define _POSIX_C_SOURCE 200809L

#include "model_file.h"

#include "pose.h"

#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- encoding helpers --------------------------------------------------- */

static void put_f64(uint8_t *p, double v) {
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    hs__put_le64(p, u);
}
static double get_f64(const uint8_t *p) {
    uint64_t u = hs__le64(p);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}
/* Two's complement without implementation-defined conversions. */
static int32_t get_i32(const uint8_t *p) {
    uint32_t u = hs__le32(p);
    return u <= 0x7fffffffu ? (int32_t)u : (int32_t)(-(int64_t)(~u) - 1);
}
static void put_i32(uint8_t *p, int32_t v) { hs__put_le32(p, (uint32_t)v); }

static uint64_t fnv1a(const uint8_t *p, size_t n, uint64_t h) {
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

uint64_t hs__hsm_checksum(const uint8_t *data, size_t size) {
    uint64_t h = fnv1a(data, HS__HSM_OFF_CHECKSUM, 0xcbf29ce484222325ull);
    return fnv1a(data + HS__HSM_HEADER_SIZE, size - HS__HSM_HEADER_SIZE, h);
}

/* ---- sections ------------------------------------------------------------ */

enum { S_TOPO, S_BASV, S_BASL, S_SKIN, S_FRAM, S_DOFS, S_BSIG, S_POSE, S_META, S_COUNT };
static const char section_tags[S_COUNT][5] = {"TOPO", "BASV", "BASL", "SKIN", "FRAM", "DOFS", "BSIG", "POSE", "META"};
/* POSE (the learned pose prior) is newer than the format's first files:
 * optional, and skipped by readers that predate it (unknown tags are) */
static const bool section_required[S_COUNT] = {true, true, true, true, true, true, false, false, false};

/* Byte sizes of the sections of a model with these counts (uint64: no
 * overflow for any count below 2^32). */
static void section_sizes(uint64_t nv, uint64_t nf, uint64_t K, uint64_t ndof, uint64_t pose_n, uint64_t meta,
                          uint64_t *size) {
    size[S_TOPO] = 8 + 12 * nf;
    size[S_BASV] = 8 + 24 * K * nv;
    size[S_BASL] = 8 + 8 * 3 * HS_NUM_JOINTS * K;
    size[S_SKIN] = 8 + (uint64_t)(4 + 8) * HS_MAX_INFLUENCES * nv;
    size[S_FRAM] = 8 + 8 * 9 * HS_NUM_JOINTS;
    size[S_DOFS] = 8 + (uint64_t)HS__HSM_DOF_RECORD * ndof;
    size[S_BSIG] = 8 + 8 * K;
    size[S_POSE] = 8 + 8 * pose_n + 8 * pose_n * pose_n;
    size[S_META] = meta;
}

/* Metadata must be empty or a JSON object (no NUL bytes). */
static bool metadata_ok(const char *text, size_t len, char *why, size_t why_cap) {
    if (len == 0) return true;
    if (memchr(text, 0, len)) { snprintf(why, why_cap, "contains a NUL byte"); return false; }
    json_error_t e;
    json_t *j = json_loadb(text, len, JSON_REJECT_DUPLICATES, &e);
    if (!j) { snprintf(why, why_cap, "is not valid JSON (%s, at byte %d)", e.text, e.position); return false; }
    bool obj = json_is_object(j);
    json_decref(j);
    if (!obj) snprintf(why, why_cap, "is not a JSON object");
    return obj;
}

/* ---- saving ------------------------------------------------------------- */

static uint64_t align8(uint64_t x) { return (x + 7) & ~(uint64_t)7; }

/* Checks the model and computes the file size and section offsets. */
static hs_status plan(const hs_model *m, const char *fn, uint64_t *offset, uint64_t *size, uint64_t *total) {
    HS_TRY(hs__model_check(m, fn));
    size_t meta = m->metadata ? strlen(m->metadata) : 0;
    char why[256];
    if (meta > HS__HSM_MAX_META)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: metadata is %zu bytes, more than the %u allowed", fn, meta,
                         HS__HSM_MAX_META);
    if (!metadata_ok(m->metadata, meta, why, sizeof why))
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: the model's metadata %s", fn, why);
    section_sizes((uint64_t)m->nv, (uint64_t)m->nf, (uint64_t)m->K, (uint64_t)m->ndof, (uint64_t)m->pose_n, meta,
                  size);
    uint64_t at = HS__HSM_HEADER_SIZE + (uint64_t)HS__HSM_ENTRY_SIZE * S_COUNT;
    for (int s = 0; s < S_COUNT; s++) {
        at = align8(at);
        offset[s] = at;
        at += size[s];
    }
    if (at > HS__HSM_MAX_FILE || at > SIZE_MAX)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: the model would need %llu bytes, more than the %llu allowed",
                         fn, (unsigned long long)at, (unsigned long long)HS__HSM_MAX_FILE);
    *total = at;
    return HS_OK;
}

/* Serializes into out (total bytes, zeroed here first so padding is 0). */
static void serialize(const hs_model *m, const uint64_t *offset, const uint64_t *size, uint64_t total,
                      uint8_t *out) {
    memset(out, 0, (size_t)total);
    memcpy(out, HS__HSM_MAGIC, 8);
    hs__put_le32(out + HS__HSM_OFF_FORMAT, HS__HSM_FORMAT_VERSION);
    hs__put_le32(out + HS__HSM_OFF_WRITER, (uint32_t)HS_VERSION);
    hs__put_le32(out + HS__HSM_OFF_FLAGS, 0);
    hs__put_le32(out + HS__HSM_OFF_COUNT, S_COUNT);
    hs__put_le64(out + HS__HSM_OFF_SIZE, total);
    for (int s = 0; s < S_COUNT; s++) {
        uint8_t *e = out + HS__HSM_HEADER_SIZE + HS__HSM_ENTRY_SIZE * s;
        memcpy(e, section_tags[s], 4);
        hs__put_le64(e + 8, offset[s]);
        hs__put_le64(e + 16, size[s]);
    }
    size_t nv = (size_t)m->nv, nf = (size_t)m->nf, K = (size_t)m->K;
    uint8_t *p = out + offset[S_TOPO];
    hs__put_le32(p, (uint32_t)nv);
    hs__put_le32(p + 4, (uint32_t)nf);
    for (size_t i = 0; i < 3 * nf; i++) put_i32(p + 8 + 4 * i, m->faces[i]);
    p = out + offset[S_BASV];
    hs__put_le32(p, (uint32_t)K);
    hs__put_le32(p + 4, (uint32_t)nv);
    for (size_t i = 0; i < 3 * nv * K; i++) put_f64(p + 8 + 8 * i, m->basis_v[i]);
    p = out + offset[S_BASL];
    hs__put_le32(p, (uint32_t)K);
    hs__put_le32(p + 4, HS_NUM_JOINTS);
    for (size_t i = 0; i < 3 * HS_NUM_JOINTS * K; i++) put_f64(p + 8 + 8 * i, m->basis_l[i]);
    p = out + offset[S_SKIN];
    hs__put_le32(p, (uint32_t)nv);
    hs__put_le32(p + 4, HS_MAX_INFLUENCES);
    size_t ns = HS_MAX_INFLUENCES * nv;
    for (size_t i = 0; i < ns; i++) put_i32(p + 8 + 4 * i, m->skin_j[i]);
    for (size_t i = 0; i < ns; i++) put_f64(p + 8 + 4 * ns + 8 * i, m->skin_w[i]);
    p = out + offset[S_FRAM];
    hs__put_le32(p, HS_NUM_JOINTS);
    for (size_t i = 0; i < 9 * HS_NUM_JOINTS; i++) put_f64(p + 8 + 8 * i, m->frames[i]);
    p = out + offset[S_DOFS];
    hs__put_le32(p, (uint32_t)m->ndof);
    hs__put_le32(p + 4, HS__HSM_DOF_RECORD);
    for (int d = 0; d < m->ndof; d++) {
        const hs__dof *q = &m->dofs[d];
        uint8_t *r = p + 8 + (size_t)HS__HSM_DOF_RECORD * d;
        /* the name up to its NUL; the rest of the field stays 0 */
        size_t len = strnlen(q->name, HS__DOF_NAME_CAP - 1);
        memcpy(r, q->name, len);
        put_i32(r + 48, q->joint);
        put_i32(r + 52, q->kind);
        put_i32(r + 56, q->axis);
        put_i32(r + 60, q->sign);
        put_f64(r + 64, q->lower);
        put_f64(r + 72, q->upper);
    }
    p = out + offset[S_BSIG];
    hs__put_le32(p, (uint32_t)K);
    for (size_t k = 0; k < K; k++) put_f64(p + 8 + 8 * k, m->beta_sigma[k]);
    p = out + offset[S_POSE];
    const size_t pn = (size_t)m->pose_n;
    hs__put_le32(p, (uint32_t)pn);
    for (size_t i = 0; i < pn; i++) put_f64(p + 8 + 8 * i, m->pose_mean[i]);
    for (size_t i = 0; i < pn * pn; i++) put_f64(p + 8 + 8 * pn + 8 * i, m->pose_cov[i]);
    if (size[S_META]) memcpy(out + offset[S_META], m->metadata, (size_t)size[S_META]);
    hs__put_le64(out + HS__HSM_OFF_CHECKSUM, hs__hsm_checksum(out, (size_t)total));
}

hs_status hs_model_save_memory(const hs_model *m, void *buffer, size_t capacity, size_t *size_out) {
    const char *fn = "hs_model_save_memory";
    HS_TRY(hs__check_ptr(size_out, fn, "size"));
    uint64_t offset[S_COUNT], size[S_COUNT], total;
    HS_TRY(plan(m, fn, offset, size, &total));
    *size_out = (size_t)total;
    if (capacity == 0) { hs__clear_error(); return HS_OK; }
    HS_TRY(hs__check_ptr(buffer, fn, "buffer"));
    if (capacity < total)
        return hs__error(HS_ERR_BUFFER_TOO_SMALL, "%s: the buffer holds %zu bytes, %llu are needed", fn, capacity,
                         (unsigned long long)total);
    serialize(m, offset, size, total, buffer);
    hs__clear_error();
    return HS_OK;
}

/* Writes all of buf to fd, retrying short writes and EINTR. */

hs_status hs_model_save(const hs_model *m, const char *path) {
    const char *fn = "hs_model_save";
    if (!path || !path[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: path is NULL or empty", fn);
    uint64_t offset[S_COUNT], size[S_COUNT], total;
    HS_TRY(plan(m, fn, offset, size, &total));
    uint8_t *buf = hs__alloc((size_t)total, 1, "model file image");
    if (!buf) return HS_ERR_NO_MEMORY;
    serialize(m, offset, size, total, buf);
    hs_status st = hs__write_file_atomic(fn, path, buf, (size_t)total);
    free(buf);
    if (st == HS_OK) hs__clear_error();
    return st;
}

/* ---- loading ------------------------------------------------------------ */

#define FAIL(status, ...) return fail_at(status, fn, src, __VA_ARGS__)

static hs_status fail_at(hs_status st, const char *fn, const char *src, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static hs_status fail_at(hs_status st, const char *fn, const char *src, const char *fmt, ...) {
    char msg[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return hs__error(st, "%s: %s: %s", fn, src, msg);
}

static void tag_text(const uint8_t *t, char *out) {
    for (int i = 0; i < 4; i++) out[i] = (t[i] >= 0x21 && t[i] <= 0x7e) ? (char)t[i] : '?';
    out[4] = 0;
}

/* The header checks shared by the file and memory loaders: magic, version,
 * declared size against `have` bytes. Needs have >= 0 bytes of d. */
static hs_status check_header(const uint8_t *d, size_t have, uint64_t actual, const char *fn, const char *src) {
    size_t cmp = have < 8 ? have : 8;
    if (memcmp(d, HS__HSM_MAGIC, cmp) != 0)
        FAIL(HS_ERR_FORMAT, "not a handshape model (the file does not start with \"HSMODEL\")");
    if (actual < HS__HSM_HEADER_SIZE)
        FAIL(HS_ERR_FORMAT, "truncated: %llu bytes, shorter than the %d-byte header", (unsigned long long)actual,
             HS__HSM_HEADER_SIZE);
    uint32_t version = hs__le32(d + HS__HSM_OFF_FORMAT);
    if (version == 0) FAIL(HS_ERR_FORMAT, "format version 0 is invalid");
    if (version > HS__HSM_FORMAT_VERSION)
        FAIL(HS_ERR_UNSUPPORTED, "model format version %u; this library reads up to %u (written by library %u)",
             version, HS__HSM_FORMAT_VERSION, hs__le32(d + HS__HSM_OFF_WRITER));
    uint64_t declared = hs__le64(d + HS__HSM_OFF_SIZE);
    if (declared > actual)
        FAIL(HS_ERR_FORMAT, "truncated: the header declares %llu bytes, only %llu are present",
             (unsigned long long)declared, (unsigned long long)actual);
    if (declared < actual)
        FAIL(HS_ERR_FORMAT, "the header declares %llu bytes, but %llu are present (trailing data)",
             (unsigned long long)declared, (unsigned long long)actual);
    if (declared > HS__HSM_MAX_FILE)
        FAIL(HS_ERR_OUT_OF_RANGE, "file size %llu exceeds the %llu-byte limit", (unsigned long long)declared,
             (unsigned long long)HS__HSM_MAX_FILE);
    return HS_OK;
}

typedef struct section { const uint8_t *p; uint64_t size; bool present; } section;

/* Decoded arrays, freed together. */
typedef struct decoded {
    int32_t *faces, *skin_j;
    double *basis_v, *basis_l, *skin_w, *sigma, *pose_mean, *pose_cov;
    hs__dof *dofs;
    char *meta;
} decoded;

static void decoded_free(decoded *x) {
    free(x->faces); free(x->skin_j); free(x->basis_v); free(x->basis_l);
    free(x->skin_w); free(x->sigma); free(x->dofs); free(x->meta);
    free(x->pose_mean); free(x->pose_cov);
}

static hs_status parse(const uint8_t *d, size_t n, const char *fn, const char *src, hs_model **out) {
    HS_TRY(check_header(d, n, n, fn, src));
    uint32_t count = hs__le32(d + HS__HSM_OFF_COUNT);
    if (count == 0 || count > HS__HSM_MAX_SECTIONS)
        FAIL(HS_ERR_FORMAT, "section count %u is outside [1, %u]", count, HS__HSM_MAX_SECTIONS);
    uint64_t table_end = HS__HSM_HEADER_SIZE + (uint64_t)HS__HSM_ENTRY_SIZE * count;
    if (table_end > n)
        FAIL(HS_ERR_FORMAT, "truncated: the section table of %u entries ends at byte %llu, the file has %zu",
             count, (unsigned long long)table_end, n);
    uint64_t stored = hs__le64(d + HS__HSM_OFF_CHECKSUM), computed = hs__hsm_checksum(d, n);
    if (stored != computed)
        FAIL(HS_ERR_FORMAT, "corrupt: checksum 0x%016llx does not match the stored 0x%016llx",
             (unsigned long long)computed, (unsigned long long)stored);
    uint32_t flags = hs__le32(d + HS__HSM_OFF_FLAGS);
    if (flags != 0) FAIL(HS_ERR_UNSUPPORTED, "header flags 0x%08x are not known to this library", flags);

    /* The section table: tags, bounds, duplicates, overlaps. */
    section sec[S_COUNT] = {{0}};
    uint64_t off[HS__HSM_MAX_SECTIONS], len[HS__HSM_MAX_SECTIONS];
    int order[HS__HSM_MAX_SECTIONS];
    for (uint32_t i = 0; i < count; i++) {
        const uint8_t *e = d + HS__HSM_HEADER_SIZE + (size_t)HS__HSM_ENTRY_SIZE * i;
        char tag[5];
        tag_text(e, tag);
        for (int c = 0; c < 4; c++)
            if (e[c] < 0x21 || e[c] > 0x7e)
                FAIL(HS_ERR_FORMAT, "section %u: tag byte %d is 0x%02x, not printable ASCII", i, c, e[c]);
        for (uint32_t j = 0; j < i; j++)
            if (memcmp(e, d + HS__HSM_HEADER_SIZE + (size_t)HS__HSM_ENTRY_SIZE * j, 4) == 0)
                FAIL(HS_ERR_FORMAT, "section %u: duplicate section %s (also section %u)", i, tag, j);
        if (hs__le32(e + 4) != 0)
            FAIL(HS_ERR_FORMAT, "section %u (%s): reserved field is 0x%08x, not 0", i, tag, hs__le32(e + 4));
        off[i] = hs__le64(e + 8);
        len[i] = hs__le64(e + 16);
        if (off[i] < table_end || off[i] > n || len[i] > n - off[i])
            FAIL(HS_ERR_FORMAT, "section %u (%s): bytes [%llu, +%llu) are outside the data area [%llu, %zu)", i,
                 tag, (unsigned long long)off[i], (unsigned long long)len[i], (unsigned long long)table_end, n);
        /* insertion by offset, for the overlap check */
        int k = (int)i;
        while (k > 0 && off[order[k - 1]] > off[i]) { order[k] = order[k - 1]; k--; }
        order[k] = (int)i;
        for (int s = 0; s < S_COUNT; s++)
            if (memcmp(e, section_tags[s], 4) == 0) sec[s] = (section){d + off[i], len[i], true};
        /* unknown tags are skipped (after these checks) */
    }
    for (uint32_t k = 1; k < count; k++) {
        int a = order[k - 1], b = order[k];
        if (off[a] + len[a] > off[b]) {
            char ta[5], tb[5];
            tag_text(d + HS__HSM_HEADER_SIZE + (size_t)HS__HSM_ENTRY_SIZE * a, ta);
            tag_text(d + HS__HSM_HEADER_SIZE + (size_t)HS__HSM_ENTRY_SIZE * b, tb);
            FAIL(HS_ERR_FORMAT, "sections %s and %s overlap ([%llu, %llu) and [%llu, %llu))", ta, tb,
                 (unsigned long long)off[a], (unsigned long long)(off[a] + len[a]), (unsigned long long)off[b],
                 (unsigned long long)(off[b] + len[b]));
        }
    }
    for (int s = 0; s < S_COUNT; s++)
        if (section_required[s] && !sec[s].present) FAIL(HS_ERR_FORMAT, "required section %s is missing", section_tags[s]);
    for (int s = 0; s < S_META; s++)
        if (sec[s].present && sec[s].size < 8)
            FAIL(HS_ERR_FORMAT, "section %s: %llu bytes, shorter than its 8-byte header", section_tags[s],
                 (unsigned long long)sec[s].size);

    /* Counts, against the limits and each other, then exact sizes. */
    uint32_t nv = hs__le32(sec[S_TOPO].p), nf = hs__le32(sec[S_TOPO].p + 4);
    uint32_t K = hs__le32(sec[S_BASV].p), ndof = hs__le32(sec[S_DOFS].p);
    if (nv < 4 || nv > HS__MAX_MODEL_VERTICES)
        FAIL(HS_ERR_OUT_OF_RANGE, "section TOPO: vertex count %u is outside [4, %d]", nv, HS__MAX_MODEL_VERTICES);
    if (nf < 1 || nf > 2u * HS__MAX_MODEL_VERTICES + 8)
        FAIL(HS_ERR_OUT_OF_RANGE, "section TOPO: face count %u is outside [1, %d]", nf, 2 * HS__MAX_MODEL_VERTICES + 8);
    if (K < 1 || K > HS__MAX_COMPONENTS)
        FAIL(HS_ERR_OUT_OF_RANGE, "section BASV: component count K = %u is outside [1, %d]", K, HS__MAX_COMPONENTS);
    if (hs__le32(sec[S_BASV].p + 4) != nv)
        FAIL(HS_ERR_FORMAT, "section BASV: vertex count %u differs from TOPO's %u", hs__le32(sec[S_BASV].p + 4), nv);
    if (hs__le32(sec[S_BASL].p) != K)
        FAIL(HS_ERR_FORMAT, "section BASL: component count %u differs from BASV's K = %u", hs__le32(sec[S_BASL].p), K);
    if (hs__le32(sec[S_BASL].p + 4) != HS_NUM_JOINTS)
        FAIL(HS_ERR_FORMAT, "section BASL: joint count %u is not %d", hs__le32(sec[S_BASL].p + 4), HS_NUM_JOINTS);
    if (hs__le32(sec[S_SKIN].p) != nv)
        FAIL(HS_ERR_FORMAT, "section SKIN: vertex count %u differs from TOPO's %u", hs__le32(sec[S_SKIN].p), nv);
    if (hs__le32(sec[S_SKIN].p + 4) != HS_MAX_INFLUENCES)
        FAIL(HS_ERR_FORMAT, "section SKIN: influences per vertex %u is not %d", hs__le32(sec[S_SKIN].p + 4),
             HS_MAX_INFLUENCES);
    if (hs__le32(sec[S_FRAM].p) != HS_NUM_JOINTS || hs__le32(sec[S_FRAM].p + 4) != 0)
        FAIL(HS_ERR_FORMAT, "section FRAM: joint count %u / reserved %u are not %d / 0", hs__le32(sec[S_FRAM].p),
             hs__le32(sec[S_FRAM].p + 4), HS_NUM_JOINTS);
    if (ndof < 6 || ndof > HS__MAX_DOFS)
        FAIL(HS_ERR_OUT_OF_RANGE, "section DOFS: pose DOF count %u is outside [6, %d]", ndof, HS__MAX_DOFS);
    if (hs__le32(sec[S_DOFS].p + 4) != HS__HSM_DOF_RECORD)
        FAIL(HS_ERR_FORMAT, "section DOFS: record size %u is not %d", hs__le32(sec[S_DOFS].p + 4), HS__HSM_DOF_RECORD);
    if (sec[S_BSIG].present && (hs__le32(sec[S_BSIG].p) != K || hs__le32(sec[S_BSIG].p + 4) != 0))
        FAIL(HS_ERR_FORMAT, "section BSIG: count %u / reserved %u are not K = %u / 0", hs__le32(sec[S_BSIG].p),
             hs__le32(sec[S_BSIG].p + 4), K);
    uint32_t pose_n = sec[S_POSE].present ? hs__le32(sec[S_POSE].p) : 0;
    if (pose_n > HS__MAX_DOFS) /* before its size is computed from it */
        FAIL(HS_ERR_OUT_OF_RANGE, "section POSE: count %u is more than %d", pose_n, HS__MAX_DOFS);
    uint64_t meta = sec[S_META].present ? sec[S_META].size : 0;
    if (meta > HS__HSM_MAX_META)
        FAIL(HS_ERR_OUT_OF_RANGE, "section META: %llu bytes, more than the %u allowed", (unsigned long long)meta,
             HS__HSM_MAX_META);
    uint64_t want[S_COUNT];
    section_sizes(nv, nf, K, ndof, pose_n, meta, want);
    for (int s = 0; s < S_META; s++)
        if (sec[s].present && sec[s].size != want[s])
            FAIL(HS_ERR_FORMAT, "section %s: %llu bytes, but its counts (nv = %u, nf = %u, K = %u, DOFs = %u) need %llu",
                 section_tags[s], (unsigned long long)sec[s].size, nv, nf, K, ndof, (unsigned long long)want[s]);
    if (sec[S_POSE].present && ((pose_n != 0 && pose_n != ndof - 6) || hs__le32(sec[S_POSE].p + 4) != 0))
        FAIL(HS_ERR_FORMAT, "section POSE: count %u / reserved %u are not 0 or %u joint DOFs / 0", pose_n,
             hs__le32(sec[S_POSE].p + 4), ndof - 6);
    char why[256];
    if (!metadata_ok((const char *)sec[S_META].p, (size_t)meta, why, sizeof why))
        FAIL(HS_ERR_FORMAT, "section META: the metadata %s", why);

    /* DOF records: NUL-terminated, zero-padded names; limits that are a
     * number or the matching infinity. */
    const uint8_t *dp = sec[S_DOFS].p + 8;
    for (uint32_t q = 0; q < ndof; q++) {
        const uint8_t *r = dp + (size_t)HS__HSM_DOF_RECORD * q;
        const uint8_t *nul = memchr(r, 0, HS__DOF_NAME_CAP);
        if (!nul || nul == r) FAIL(HS_ERR_FORMAT, "section DOFS: DOF %u has an empty or unterminated name", q);
        for (const uint8_t *z = nul; z < r + HS__DOF_NAME_CAP; z++)
            if (*z) FAIL(HS_ERR_FORMAT, "section DOFS: DOF %u's name field is not zero-padded after its NUL", q);
        double lo = get_f64(r + 64), hi = get_f64(r + 72);
        if (isnan(lo) || isnan(hi) || lo == HUGE_VAL || hi == -HUGE_VAL)
            FAIL(HS_ERR_FORMAT, "section DOFS: DOF %u (%s) has limits [%g, %g]", q, (const char *)r, lo, hi);
    }

    /* Decode. Every size below is bounded by the bytes present. */
    decoded x = {0};
    size_t nvs = nv, nfs = nf, Ks = K, ns = HS_MAX_INFLUENCES * nvs;
    x.faces = hs__alloc(3 * nfs, sizeof(int32_t), "model faces");
    x.basis_v = hs__alloc(3 * nvs * Ks, sizeof(double), "model vertex basis");
    x.basis_l = hs__alloc(3 * HS_NUM_JOINTS * Ks, sizeof(double), "model joint basis");
    x.skin_j = hs__alloc(ns, sizeof(int32_t), "skin joints");
    x.skin_w = hs__alloc(ns, sizeof(double), "skin weights");
    x.sigma = hs__calloc(Ks, sizeof(double), "beta sigma");
    x.dofs = hs__calloc(ndof, sizeof(hs__dof), "pose DOFs");
    x.meta = meta ? hs__alloc((size_t)meta + 1, 1, "model metadata") : NULL;
    if (pose_n) {
        x.pose_mean = hs__alloc(pose_n, sizeof(double), "pose prior");
        x.pose_cov = hs__alloc((size_t)pose_n * pose_n, sizeof(double), "pose prior");
    }
    if (!x.faces || !x.basis_v || !x.basis_l || !x.skin_j || !x.skin_w || !x.sigma || !x.dofs || (meta && !x.meta) ||
        (pose_n && (!x.pose_mean || !x.pose_cov))) {
        decoded_free(&x);
        return HS_ERR_NO_MEMORY;
    }
    const uint8_t *p = sec[S_TOPO].p + 8;
    for (size_t i = 0; i < 3 * nfs; i++) x.faces[i] = get_i32(p + 4 * i);
    p = sec[S_BASV].p + 8;
    for (size_t i = 0; i < 3 * nvs * Ks; i++) x.basis_v[i] = get_f64(p + 8 * i);
    p = sec[S_BASL].p + 8;
    for (size_t i = 0; i < 3 * HS_NUM_JOINTS * Ks; i++) x.basis_l[i] = get_f64(p + 8 * i);
    p = sec[S_SKIN].p + 8;
    for (size_t i = 0; i < ns; i++) x.skin_j[i] = get_i32(p + 4 * i);
    for (size_t i = 0; i < ns; i++) x.skin_w[i] = get_f64(p + 4 * ns + 8 * i);
    double frames[9 * HS_NUM_JOINTS];
    p = sec[S_FRAM].p + 8;
    for (int i = 0; i < 9 * HS_NUM_JOINTS; i++) frames[i] = get_f64(p + 8 * i);
    for (uint32_t q = 0; q < ndof; q++) {
        const uint8_t *r = dp + (size_t)HS__HSM_DOF_RECORD * q;
        hs__dof *o = &x.dofs[q];
        memcpy(o->name, r, HS__DOF_NAME_CAP);
        o->joint = get_i32(r + 48);
        o->kind = get_i32(r + 52);
        o->axis = get_i32(r + 56);
        o->sign = get_i32(r + 60);
        o->lower = get_f64(r + 64);
        o->upper = get_f64(r + 72);
    }
    if (sec[S_BSIG].present)
        for (size_t k = 0; k < Ks; k++) x.sigma[k] = get_f64(sec[S_BSIG].p + 8 + 8 * k);
    for (size_t i = 0; i < pose_n; i++) x.pose_mean[i] = get_f64(sec[S_POSE].p + 8 + 8 * i);
    for (size_t i = 0; i < (size_t)pose_n * pose_n; i++)
        x.pose_cov[i] = get_f64(sec[S_POSE].p + 8 + 8 * (size_t)pose_n + 8 * i);
    if (meta) {
        memcpy(x.meta, sec[S_META].p, (size_t)meta);
        x.meta[meta] = 0;
    }
    hs__model_parts parts = {.nv = (int)nv, .nf = (int)nf, .K = (int)K, .ndof = (int)ndof, .faces = x.faces,
                             .basis_v = x.basis_v, .basis_l = x.basis_l, .skin_j = x.skin_j, .skin_w = x.skin_w,
                             .dofs = x.dofs, .beta_sigma = x.sigma, .metadata = x.meta, .frames = frames,
                             .pose_n = (int)pose_n, .pose_mean = x.pose_mean, .pose_cov = x.pose_cov};
    hs_status st = hs__model_create(&parts, out);
    decoded_free(&x);
    if (st != HS_OK && st != HS_ERR_NO_MEMORY) {
        char inner[768];
        snprintf(inner, sizeof inner, "%s", hs_last_error());
        return hs__error(st, "%s: %s: invalid content: %s", fn, src, inner);
    }
    return st;
}

hs_status hs_model_load_memory(const void *data, size_t size, hs_model **out) {
    const char *fn = "hs_model_load_memory";
    HS_TRY(hs__check_ptr(out, fn, "out"));
    if (!data && size) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: data is NULL with size %zu", fn, size);
    static const uint8_t empty[1] = {0};
    hs_model *m = NULL;
    HS_TRY(parse(data ? data : empty, size, fn, "memory buffer", &m));
    *out = m;
    hs__clear_error();
    return HS_OK;
}

hs_status hs_model_load(const char *path, hs_model **out) {
    const char *fn = "hs_model_load";
    if (!path || !path[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: path is NULL or empty", fn);
    HS_TRY(hs__check_ptr(out, fn, "out"));
    char src[4096 + 8];
    snprintf(src, sizeof src, "'%s'", path);
    FILE *fp = fopen(path, "rb");
    if (!fp) return hs__error(HS_ERR_IO, "%s: cannot open '%s': %s", fn, path, strerror(errno));
    struct stat stt;
    if (fstat(fileno(fp), &stt) != 0) {
        int e = errno;
        fclose(fp);
        return hs__error(HS_ERR_IO, "%s: cannot stat '%s': %s", fn, path, strerror(e));
    }
    if (!S_ISREG(stt.st_mode)) {
        fclose(fp);
        return hs__error(HS_ERR_IO, "%s: '%s' is not a regular file", fn, path);
    }
    uint64_t actual = (uint64_t)stt.st_size;
    /* The header first: nothing is allocated before the size it declares
     * is known to match the file and the limit. */
    uint8_t head[HS__HSM_HEADER_SIZE] = {0};
    size_t got = fread(head, 1, sizeof head, fp);
    hs_status st = check_header(head, got, actual, fn, src);
    if (st == HS_OK && got < sizeof head)
        st = hs__error(HS_ERR_IO, "%s: reading '%s' failed (the file shrank while being read)", fn, path);
    uint8_t *buf = NULL;
    if (st == HS_OK) {
        buf = hs__alloc((size_t)actual, 1, "model file contents");
        if (!buf) st = HS_ERR_NO_MEMORY;
    }
    if (st == HS_OK) {
        memcpy(buf, head, sizeof head);
        size_t rest = (size_t)actual - sizeof head;
        if (fread(buf + sizeof head, 1, rest, fp) != rest || ferror(fp))
            st = hs__error(HS_ERR_IO, "%s: reading '%s' failed: %s", fn, path,
                           ferror(fp) ? strerror(errno) : "the file shrank while being read");
    }
    fclose(fp);
    hs_model *m = NULL;
    if (st == HS_OK) st = parse(buf, (size_t)actual, fn, src, &m);
    free(buf);
    if (st != HS_OK) return st;
    *out = m;
    hs__clear_error();
    return HS_OK;
}

/* ---- accessors ---------------------------------------------------------- */

hs_status hs_model_get_beta_sigma(const hs_model *m, double *sigma, size_t count) {
    const char *fn = "hs_model_get_beta_sigma";
    HS_TRY(hs__model_check(m, fn));
    HS_TRY(hs__check_ptr(sigma, fn, "sigma"));
    HS_TRY(hs__check_count(count, (size_t)m->K, fn, "sigma"));
    memcpy(sigma, m->beta_sigma, sizeof(double) * (size_t)m->K);
    hs__clear_error();
    return HS_OK;
}

int hs_model_pose_prior_dofs(const hs_model *m) {
    return m && m->magic == HS__MODEL_MAGIC ? m->pose_n : 0;
}

hs_status hs_model_get_pose_prior(const hs_model *m, double *mean, size_t mean_count, double *cov,
                                  size_t cov_count) {
    const char *fn = "hs_model_get_pose_prior";
    HS_TRY(hs__model_check(m, fn));
    if (m->pose_n == 0) return hs__error(HS_ERR_OUT_OF_RANGE, "%s: the model has no pose prior", fn);
    const size_t n = (size_t)m->pose_n;
    if (mean) HS_TRY(hs__check_count(mean_count, n, fn, "mean"));
    if (cov) HS_TRY(hs__check_count(cov_count, n * n, fn, "cov"));
    if (mean) memcpy(mean, m->pose_mean, sizeof(double) * n);
    if (cov) memcpy(cov, m->pose_cov, sizeof(double) * n * n);
    hs__clear_error();
    return HS_OK;
}

const char *hs_model_metadata(const hs_model *m) {
    if (!m || m->magic != HS__MODEL_MAGIC || !m->metadata) return "";
    return m->metadata;
}

hs_status hs_model_create_from_basis(const hs_model *tmpl, int K, const double *vertices, size_t vertices_count,
                                     const double *joints, size_t joints_count, const double *beta_sigma,
                                     size_t sigma_count, const char *metadata, hs_model **out) {
    const char *fn = "hs_model_create_from_basis";
    HS_TRY(hs__model_check(tmpl, fn));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    HS_TRY(hs__check_ptr(vertices, fn, "vertices"));
    HS_TRY(hs__check_ptr(joints, fn, "joints"));
    if (K < 1 || K > HS__MAX_COMPONENTS)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: K = %d is outside [1, %d]", fn, K, HS__MAX_COMPONENTS);
    if (vertices_count != (size_t)K * 3 * (size_t)tmpl->nv)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: vertices has %zu values, K * 3 * %d = %zu are needed", fn,
                         vertices_count, tmpl->nv, (size_t)K * 3 * (size_t)tmpl->nv);
    if (joints_count != (size_t)K * 3 * HS_NUM_JOINTS)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: joints has %zu values, K * 75 = %zu are needed", fn,
                         joints_count, (size_t)K * 3 * HS_NUM_JOINTS);
    if (beta_sigma && sigma_count != (size_t)K)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: beta_sigma has %zu values, K = %d are needed", fn,
                         sigma_count, K);
    if (metadata) {
        size_t len = strlen(metadata);
        char why[256];
        if (len > HS__HSM_MAX_META)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: metadata is %zu bytes, more than the %u allowed", fn, len,
                             HS__HSM_MAX_META);
        if (!metadata_ok(metadata, len, why, sizeof why))
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: metadata %s", fn, why);
    }
    hs__model_parts parts = {.nv = tmpl->nv, .nf = tmpl->nf, .K = K, .ndof = tmpl->ndof, .faces = tmpl->faces,
                             .basis_v = vertices, .basis_l = joints, .skin_j = tmpl->skin_j,
                             .skin_w = tmpl->skin_w, .dofs = tmpl->dofs, .beta_sigma = beta_sigma,
                             .metadata = metadata && metadata[0] ? metadata : NULL, .frames = NULL};
    hs_model *m = NULL;
    hs_status st = hs__model_create(&parts, &m);
    if (st != HS_OK) {
        if (st != HS_ERR_NO_MEMORY) {
            char inner[768];
            snprintf(inner, sizeof inner, "%s", hs_last_error());
            return hs__error(st, "%s: %s", fn, inner);
        }
        return st;
    }
    *out = m;
    hs__clear_error();
    return HS_OK;
}
