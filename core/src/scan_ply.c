/*
 * scan_ply.c — PLY point clouds from memory.
 *
 * Accepted: "format ascii 1.0" and "format binary_little_endian 1.0";
 * "binary_big_endian" is rejected (HS_ERR_UNSUPPORTED) with a message saying
 * so. The element "vertex" must have float or double x, y, z and may have
 * float/double nx, ny, nz (all three or none); its other properties, list
 * properties, and all other elements (faces, ...) are skipped, including
 * elements that come before "vertex". Every declared count is checked
 * against what the rest of the file can hold before anything is allocated,
 * and every value must be finite. ASCII numbers are parsed by our own
 * locale-independent reader (strtod would follow the host's LC_NUMERIC).
 */
#include "scan.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_HEADER 65536
#define MAX_ELEMENTS 32

enum { T_NONE = 0, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 };
static const int type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};

typedef struct {
    char name[32];
    int type;       /* value type (item type for lists) */
    int count_type; /* list count type; T_NONE for scalars */
} ply_prop;

typedef struct {
    char name[32];
    size_t count;
    int nprops;
    ply_prop props[HS__SCAN_MAX_PLY_PROPS];
} ply_elem;

static int parse_type(const char *t) {
    static const struct { const char *n; int t; } tab[] = {
        {"char", T_I8},    {"int8", T_I8},     {"uchar", T_U8},    {"uint8", T_U8},
        {"short", T_I16},  {"int16", T_I16},   {"ushort", T_U16},  {"uint16", T_U16},
        {"int", T_I32},    {"int32", T_I32},   {"uint", T_U32},    {"uint32", T_U32},
        {"float", T_F32},  {"float32", T_F32}, {"double", T_F64},  {"float64", T_F64}};
    for (size_t i = 0; i < sizeof tab / sizeof tab[0]; i++)
        if (strcmp(t, tab[i].n) == 0) return tab[i].t;
    return T_NONE;
}

/* Split a header line (NUL-terminated, no newline) into at most 8 tokens. */
static int tokenize(char *line, char **tok, int cap) {
    int n = 0;
    char *p = line;
    while (*p) {
        while (*p == ' ' || *p == '\t') *p++ = '\0';
        if (!*p) break;
        if (n == cap) return cap + 1;
        tok[n++] = p;
        while (*p && *p != ' ' && *p != '\t') p++;
    }
    return n;
}

static int parse_count(const char *s, size_t *out) {
    size_t v = 0;
    if (!*s) return 0;
    for (; *s; s++) {
        if (*s < '0' || *s > '9') return 0;
        if (v > (SIZE_MAX - 9) / 10) return 0;
        v = v * 10 + (size_t)(*s - '0');
    }
    *out = v;
    return 1;
}

/* ---- binary values ------------------------------------------------------- */

static int host_is_little(void) {
    uint16_t probe = 1;
    unsigned char b;
    memcpy(&b, &probe, 1);
    return b == 1;
}

static double read_bin(const unsigned char *p, int type, int little_host) {
    unsigned char b[8];
    int n = type_size[type];
    if (little_host) memcpy(b, p, (size_t)n);
    else for (int i = 0; i < n; i++) b[i] = p[n - 1 - i];
    switch (type) {
    case T_I8: { int8_t v; memcpy(&v, b, 1); return v; }
    case T_U8: return b[0];
    case T_I16: { int16_t v; memcpy(&v, b, 2); return v; }
    case T_U16: { uint16_t v; memcpy(&v, b, 2); return v; }
    case T_I32: { int32_t v; memcpy(&v, b, 4); return v; }
    case T_U32: { uint32_t v; memcpy(&v, b, 4); return v; }
    case T_F32: { float v; memcpy(&v, b, 4); return v; }
    case T_F64: { double v; memcpy(&v, b, 8); return v; }
    }
    return 0;
}

/* ---- ascii values -------------------------------------------------------- */

typedef struct {
    const char *p, *end;
    size_t line;
} ascii_rd;

/* Next whitespace-separated token; 0 at end of data. */
static int next_token(ascii_rd *r, const char **s, size_t *len) {
    while (r->p < r->end && (*r->p == ' ' || *r->p == '\t' || *r->p == '\r' || *r->p == '\n')) {
        if (*r->p == '\n') r->line++;
        r->p++;
    }
    if (r->p >= r->end) return 0;
    *s = r->p;
    while (r->p < r->end && !(*r->p == ' ' || *r->p == '\t' || *r->p == '\r' || *r->p == '\n')) r->p++;
    *len = (size_t)(r->p - *s);
    return 1;
}

/* A decimal number: [sign] digits [. digits] [e [sign] digits], or inf/nan
 * (returned as such, so that the caller reports a non-finite value).
 * Returns 0 if the token is not a number. Accuracy: within a few ulp. */
static int parse_number(const char *s, size_t len, double *out) {
    const char *p = s, *e = s + len;
    int neg = 0;
    if (p < e && (*p == '+' || *p == '-')) neg = *p++ == '-';
    size_t rest = (size_t)(e - p);
    if ((rest == 3 && (!strncmp(p, "inf", 3) || !strncmp(p, "INF", 3) || !strncmp(p, "Inf", 3))) ||
        (rest == 8 && !strncmp(p, "infinity", 8))) {
        *out = neg ? -HUGE_VAL : HUGE_VAL;
        return 1;
    }
    if (rest == 3 && (!strncmp(p, "nan", 3) || !strncmp(p, "NaN", 3) || !strncmp(p, "NAN", 3))) {
        *out = NAN;
        return 1;
    }
    uint64_t mant = 0;
    int digits = 0, exp10 = 0, any = 0;
    while (p < e && *p >= '0' && *p <= '9') {
        any = 1;
        if (digits < 19) { mant = mant * 10 + (uint64_t)(*p - '0'); if (mant) digits++; }
        else exp10++;
        p++;
    }
    if (p < e && *p == '.') {
        p++;
        while (p < e && *p >= '0' && *p <= '9') {
            any = 1;
            if (digits < 19) { mant = mant * 10 + (uint64_t)(*p - '0'); if (mant) digits++; exp10--; }
            p++;
        }
    }
    if (!any) return 0;
    if (p < e && (*p == 'e' || *p == 'E')) {
        p++;
        int eneg = 0, ex = 0, edig = 0;
        if (p < e && (*p == '+' || *p == '-')) eneg = *p++ == '-';
        while (p < e && *p >= '0' && *p <= '9') {
            if (ex < 100000) ex = ex * 10 + (*p - '0');
            edig = 1;
            p++;
        }
        if (!edig) return 0;
        exp10 += eneg ? -ex : ex;
    }
    if (p != e) return 0;
    double v = (double)mant;
    if (mant == 0) v = 0.0;
    else if (exp10 > 0) v *= pow(10.0, exp10 > 400 ? 400 : exp10);
    else if (exp10 < 0) {
        int k = -exp10;
        if (k > 300) { v /= 1e300; k -= 300; }
        v /= pow(10.0, k > 400 ? 400 : k);
    }
    *out = neg ? -v : v;
    return 1;
}

/* ---- the parser ---------------------------------------------------------- */

void hs__cloud_free(hs__cloud *c) {
    if (!c) return;
    free(c->xyz);
    free(c->nrm);
    memset(c, 0, sizeof *c);
}

static const char *const want_names[6] = {"x", "y", "z", "nx", "ny", "nz"};

hs_status hs__scan_parse_ply_memory(const void *data, size_t size, const char *name, hs__cloud *out) {
    memset(out, 0, sizeof *out);
    if (!name) name = "(ply)";
    const char *d = data;
    if (!d || size < 4 || memcmp(d, "ply", 3) != 0 || (d[3] != '\n' && d[3] != '\r'))
        return hs__error(HS_ERR_FORMAT, "%s: not a PLY file (the first line must be \"ply\")", name);
    if (size > HS__SCAN_MAX_PLY_BYTES)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %zu bytes is larger than the PLY limit", name, size);

    /* ---- header ---- */
    ply_elem *elems = hs__calloc(MAX_ELEMENTS, sizeof(ply_elem), "PLY header");
    if (!elems) return HS_ERR_NO_MEMORY;
    hs_status st = HS_OK;
    int nelem = 0, format = 0; /* 1 ascii, 2 binary little endian */
    size_t pos = (d[3] == '\r' && size > 4 && d[4] == '\n') ? 5 : 4, line_no = 1;
    int ended = 0;
    char line[512];
    while (!ended) {
        if (pos >= size || pos > MAX_HEADER) {
            st = hs__error(HS_ERR_FORMAT, pos >= size ? "%s: the header has no end_header line"
                                                      : "%s: the header is longer than 64 KiB", name);
            goto done;
        }
        line_no++;
        size_t s0 = pos;
        while (pos < size && d[pos] != '\n') pos++;
        size_t len = pos - s0;
        if (pos < size) pos++; /* the newline */
        if (len && d[s0 + len - 1] == '\r') len--;
        if (len >= sizeof line) {
            st = hs__error(HS_ERR_FORMAT, "%s: header line %zu is too long", name, line_no);
            goto done;
        }
        memcpy(line, d + s0, len);
        line[len] = '\0';
        if (memchr(line, '\0', len)) {
            st = hs__error(HS_ERR_FORMAT, "%s: header line %zu contains a NUL byte", name, line_no);
            goto done;
        }
        char *tok[9];
        int nt = tokenize(line, tok, 8);
        if (nt == 0) continue;
        if (!strcmp(tok[0], "comment") || !strcmp(tok[0], "obj_info")) continue;
        if (nt > 8) {
            st = hs__error(HS_ERR_FORMAT, "%s: header line %zu has too many words", name, line_no);
            goto done;
        }
        if (!strcmp(tok[0], "format")) {
            if (nt != 3 || strcmp(tok[2], "1.0") != 0) {
                st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: format line must be \"format <type> 1.0\"",
                               name, line_no);
                goto done;
            }
            if (format) {
                st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: a second format line", name, line_no);
                goto done;
            }
            if (!strcmp(tok[1], "ascii")) format = 1;
            else if (!strcmp(tok[1], "binary_little_endian")) format = 2;
            else if (!strcmp(tok[1], "binary_big_endian")) {
                st = hs__error(HS_ERR_UNSUPPORTED,
                               "%s: format binary_big_endian is not supported (use ascii or "
                               "binary_little_endian)", name);
                goto done;
            } else {
                st = hs__error(HS_ERR_FORMAT, "%s: unknown format \"%.40s\"", name, tok[1]);
                goto done;
            }
        } else if (!strcmp(tok[0], "element")) {
            if (nt != 3) {
                st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: \"element <name> <count>\" expected", name, line_no);
                goto done;
            }
            if (nelem == MAX_ELEMENTS) {
                st = hs__error(HS_ERR_UNSUPPORTED, "%s: more than %d elements", name, MAX_ELEMENTS);
                goto done;
            }
            ply_elem *e = &elems[nelem++];
            snprintf(e->name, sizeof e->name, "%s", tok[1]);
            if (!parse_count(tok[2], &e->count)) {
                st = hs__error(HS_ERR_FORMAT, "%s: element '%.31s' count \"%.30s\" is not a count",
                               name, e->name, tok[2]);
                goto done;
            }
        } else if (!strcmp(tok[0], "property")) {
            if (nelem == 0) {
                st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: property before any element", name, line_no);
                goto done;
            }
            ply_elem *e = &elems[nelem - 1];
            if (e->nprops == HS__SCAN_MAX_PLY_PROPS) {
                st = hs__error(HS_ERR_UNSUPPORTED, "%s: element '%s' has more than %d properties", name,
                               e->name, HS__SCAN_MAX_PLY_PROPS);
                goto done;
            }
            ply_prop *p = &e->props[e->nprops];
            const char *pname;
            if (nt == 5 && !strcmp(tok[1], "list")) {
                p->count_type = parse_type(tok[2]);
                p->type = parse_type(tok[3]);
                pname = tok[4];
                if (!p->count_type || !p->type || p->count_type == T_F32 || p->count_type == T_F64) {
                    st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: bad list types \"%.20s %.20s\"",
                                   name, line_no, tok[2], tok[3]);
                    goto done;
                }
            } else if (nt == 3) {
                p->type = parse_type(tok[1]);
                pname = tok[2];
                if (!p->type) {
                    st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: unknown property type \"%.30s\"",
                                   name, line_no, tok[1]);
                    goto done;
                }
            } else {
                st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: malformed property line", name, line_no);
                goto done;
            }
            snprintf(p->name, sizeof p->name, "%s", pname);
            for (int i = 0; i < e->nprops; i++)
                if (!strcmp(e->props[i].name, p->name)) {
                    st = hs__error(HS_ERR_FORMAT, "%s: element '%s' declares property '%s' twice", name,
                                   e->name, p->name);
                    goto done;
                }
            e->nprops++;
        } else if (!strcmp(tok[0], "end_header")) {
            ended = 1;
        } else {
            st = hs__error(HS_ERR_FORMAT, "%s: header line %zu: unknown keyword \"%.30s\"", name, line_no,
                           tok[0]);
            goto done;
        }
    }
    if (!format) {
        st = hs__error(HS_ERR_FORMAT, "%s: the header has no format line", name);
        goto done;
    }

    /* ---- find the vertex element and its x y z (nx ny nz) ---- */
    int vi = -1;
    for (int i = 0; i < nelem; i++)
        if (!strcmp(elems[i].name, "vertex")) {
            if (vi >= 0) {
                st = hs__error(HS_ERR_FORMAT, "%s: two 'vertex' elements", name);
                goto done;
            }
            vi = i;
        }
    if (vi < 0) {
        st = hs__error(HS_ERR_FORMAT, "%s: no 'vertex' element", name);
        goto done;
    }
    ply_elem *ve = &elems[vi];
    int slot[6] = {-1, -1, -1, -1, -1, -1};
    for (int i = 0; i < ve->nprops; i++)
        for (int k = 0; k < 6; k++)
            if (!strcmp(ve->props[i].name, want_names[k])) {
                if (ve->props[i].count_type || (ve->props[i].type != T_F32 && ve->props[i].type != T_F64)) {
                    st = hs__error(HS_ERR_UNSUPPORTED,
                                   "%s: vertex property '%s' must be float or double", name, want_names[k]);
                    goto done;
                }
                slot[k] = i;
            }
    for (int k = 0; k < 3; k++)
        if (slot[k] < 0) {
            st = hs__error(HS_ERR_FORMAT, "%s: element 'vertex' has no property '%s'", name, want_names[k]);
            goto done;
        }
    int nn = (slot[3] >= 0) + (slot[4] >= 0) + (slot[5] >= 0);
    if (nn != 0 && nn != 3) {
        st = hs__error(HS_ERR_FORMAT, "%s: element 'vertex' has only some of nx, ny, nz", name);
        goto done;
    }
    int has_normals = nn == 3;
    if (ve->count > HS__SCAN_MAX_PLY_POINTS) {
        st = hs__error(HS_ERR_OUT_OF_RANGE, "%s: element 'vertex' count %zu exceeds the limit %d", name,
                       ve->count, HS__SCAN_MAX_PLY_POINTS);
        goto done;
    }

    /* ---- size checks before allocating: each vertex record needs at least
     * min_rec bytes (binary: scalars + list counts; ascii: 2 per value) ---- */
    size_t remaining = size - pos;
    for (int i = 0; i <= vi; i++) {
        size_t rec = 0;
        for (int k = 0; k < elems[i].nprops; k++) {
            const ply_prop *p = &elems[i].props[k];
            rec += format == 2 ? (size_t)type_size[p->count_type ? p->count_type : p->type] : 2;
        }
        if (rec == 0 && elems[i].count > 0) {
            st = hs__error(HS_ERR_FORMAT, "%s: element '%s' has no properties", name, elems[i].name);
            goto done;
        }
        if (elems[i].count && (hs__mul_overflows(elems[i].count, rec) ||
                               elems[i].count * rec > remaining + (format == 1))) {
            st = hs__error(HS_ERR_FORMAT,
                           "%s: element '%s' declares %zu records but the file has only %zu bytes left "
                           "(truncated or a wrong count)", name, elems[i].name, elems[i].count, remaining);
            goto done;
        }
        if (i < vi) remaining -= format == 2 ? elems[i].count * rec : 0;
    }

    out->xyz = hs__alloc(ve->count, 3 * sizeof(double), "PLY points");
    if (!out->xyz) { st = HS_ERR_NO_MEMORY; goto done; }
    if (has_normals) {
        out->nrm = hs__alloc(ve->count, 3 * sizeof(double), "PLY normals");
        if (!out->nrm) { st = HS_ERR_NO_MEMORY; goto done; }
    }

    /* ---- body ---- */
    if (format == 2) {
        int lh = host_is_little();
        const unsigned char *b = (const unsigned char *)d;
        for (int i = 0; i <= vi; i++) {
            const ply_elem *e = &elems[i];
            for (size_t r = 0; r < e->count; r++) {
                double v6[6] = {0, 0, 0, 0, 0, 0};
                for (int k = 0; k < e->nprops; k++) {
                    const ply_prop *p = &e->props[k];
                    if (p->count_type) {
                        int cs = type_size[p->count_type];
                        if ((size_t)cs > size - pos) goto truncated;
                        double cnt = read_bin(b + pos, p->count_type, lh);
                        pos += (size_t)cs;
                        if (cnt < 0) {
                            st = hs__error(HS_ERR_FORMAT, "%s: element '%s' record %zu: negative list count",
                                           name, e->name, r);
                            goto done;
                        }
                        size_t need = (size_t)cnt * (size_t)type_size[p->type];
                        if (need > size - pos) goto truncated;
                        pos += need;
                        continue;
                    }
                    int ts = type_size[p->type];
                    if ((size_t)ts > size - pos) goto truncated;
                    if (i == vi)
                        for (int s = 0; s < 6; s++)
                            if (slot[s] == k) v6[s] = read_bin(b + pos, p->type, lh);
                    pos += (size_t)ts;
                }
                if (i == vi) {
                    for (int s = 0; s < (has_normals ? 6 : 3); s++)
                        if (!isfinite(v6[s])) {
                            st = hs__error(HS_ERR_FORMAT, "%s: vertex %zu: property '%s' is %g (not finite)",
                                           name, r, want_names[s], v6[s]);
                            goto done;
                        }
                    memcpy(&out->xyz[3 * r], v6, 3 * sizeof(double));
                    if (has_normals) memcpy(&out->nrm[3 * r], v6 + 3, 3 * sizeof(double));
                }
            }
        }
    } else {
        ascii_rd rd = {d + pos, d + size, line_no + 1};
        for (int i = 0; i <= vi; i++) {
            const ply_elem *e = &elems[i];
            for (size_t r = 0; r < e->count; r++) {
                double v6[6] = {0, 0, 0, 0, 0, 0};
                for (int k = 0; k < e->nprops; k++) {
                    const ply_prop *p = &e->props[k];
                    const char *ts;
                    size_t tl;
                    double v;
                    size_t items = 1;
                    if (p->count_type) {
                        if (!next_token(&rd, &ts, &tl)) goto truncated;
                        if (!parse_number(ts, tl, &v) || !(v >= 0) || v != floor(v) || v > 1e6) {
                            st = hs__error(HS_ERR_FORMAT, "%s: line %zu: bad list count \"%.*s\"", name,
                                           rd.line, (int)(tl > 30 ? 30 : tl), ts);
                            goto done;
                        }
                        items = (size_t)v;
                    }
                    for (size_t it = 0; it < items; it++) {
                        if (!next_token(&rd, &ts, &tl)) goto truncated;
                        if (!parse_number(ts, tl, &v)) {
                            st = hs__error(HS_ERR_FORMAT, "%s: line %zu: \"%.*s\" is not a number "
                                           "(element '%s' property '%s')", name, rd.line,
                                           (int)(tl > 30 ? 30 : tl), ts, e->name, p->name);
                            goto done;
                        }
                        if (i == vi && !p->count_type)
                            for (int s = 0; s < 6; s++)
                                if (slot[s] == k)
                                    v6[s] = p->type == T_F32 && isfinite(v)
                                                ? (fabs(v) > 3.4028234663852886e38 ? HUGE_VAL : (double)(float)v)
                                                : v;
                    }
                }
                if (i == vi) {
                    for (int s = 0; s < (has_normals ? 6 : 3); s++)
                        if (!isfinite(v6[s])) {
                            st = hs__error(HS_ERR_FORMAT, "%s: vertex %zu: property '%s' is %g (not finite)",
                                           name, r, want_names[s], v6[s]);
                            goto done;
                        }
                    memcpy(&out->xyz[3 * r], v6, 3 * sizeof(double));
                    if (has_normals) memcpy(&out->nrm[3 * r], v6 + 3, 3 * sizeof(double));
                }
            }
        }
    }
    out->n = ve->count;
    st = HS_OK;
    goto done;

truncated:
    st = hs__error(HS_ERR_FORMAT, "%s: truncated data (the file ends before all %zu vertices are read)",
                   name, ve->count);
done:
    free(elems);
    if (st != HS_OK) hs__cloud_free(out);
    return st;
}
