/*
 * remesh.c — isotropic remeshing on an implicit surface (see remesh.h).
 *
 * The mesh is kept as face-vertex arrays with dead flags, and per-vertex
 * lists of incident faces in one pool (a list that outgrows its room moves
 * to the end of the pool; the pool is compacted after every round). Split,
 * collapse and flip update the lists of every vertex they touch, so a pass
 * can apply any number of operations; each candidate edge is re-checked
 * when its turn comes (it may have changed). Passes repeat until nothing
 * changes.
 */
#include "remesh.h"

#include <stdlib.h>
#include <string.h>

#define RING_MAX 48

typedef struct rm_mesh {
    double *p;
    int nv, cap_v;
    int32_t *f;
    int nf, cap_f;
    uint8_t *vdead, *fdead, *bnd;
    double *L;          /* target edge length at each vertex (cached) */
    /* vertex -> faces lists in a pool: list v is pool[vs[v] .. vs[v]+vc[v]),
     * with room for vcap[v]; a list that outgrows its room moves to the end */
    int *vs, *vc, *vcap;
    int *pool;
    int pool_n, pool_cap;
} rm_mesh;

typedef struct rm_edge {
    double key;
    int a, b;
} rm_edge;

static bool rm_reserve(rm_mesh *m, int nv, int nf) {
    if (nv > (1 << 26) || nf > (1 << 26)) return false;
    if (nv > m->cap_v) {
        int c = m->cap_v ? m->cap_v : 256;
        while (c < nv) c *= 2;
        double *p = realloc(m->p, (size_t)c * 3 * sizeof *p);
        if (p) m->p = p;
        uint8_t *a = realloc(m->vdead, (size_t)c);
        if (a) m->vdead = a;
        uint8_t *b = realloc(m->bnd, (size_t)c);
        if (b) m->bnd = b;
        int *d = realloc(m->vs, (size_t)c * sizeof *d);
        if (d) m->vs = d;
        int *d2 = realloc(m->vc, (size_t)c * sizeof *d2);
        if (d2) m->vc = d2;
        int *d3 = realloc(m->vcap, (size_t)c * sizeof *d3);
        if (d3) m->vcap = d3;
        double *l = realloc(m->L, (size_t)c * sizeof *l);
        if (l) m->L = l;
        if (!p || !a || !b || !d || !d2 || !d3 || !l) return false;
        m->cap_v = c;
    }
    if (nf > m->cap_f) {
        int c = m->cap_f ? m->cap_f : 256;
        while (c < nf) c *= 2;
        int32_t *f = realloc(m->f, (size_t)c * 3 * sizeof *f);
        if (f) m->f = f;
        uint8_t *a = realloc(m->fdead, (size_t)c);
        if (a) m->fdead = a;
        if (!f || !a) return false;
        m->cap_f = c;
    }
    return true;
}

static void rm_free(rm_mesh *m) {
    free(m->p); free(m->f); free(m->vdead); free(m->fdead); free(m->bnd);
    free(m->vs); free(m->vc); free(m->vcap); free(m->pool); free(m->L);
    memset(m, 0, sizeof *m);
}

/* rebuild the vertex -> face lists (compact, with slack) */
static bool rm_build(rm_mesh *m) {
    for (int v = 0; v < m->nv; v++) m->vc[v] = 0;
    for (int f = 0; f < m->nf; f++)
        if (!m->fdead[f])
            for (int k = 0; k < 3; k++) m->vc[m->f[3 * f + k]]++;
    long total = 0;
    for (int v = 0; v < m->nv; v++) {
        m->vs[v] = (int)total;
        m->vcap[v] = m->vc[v] + 4;
        total += m->vcap[v];
        m->vc[v] = 0;
    }
    if (total > (1L << 30)) return false;
    int cap = (int)(2 * total + 1024);
    if (cap > m->pool_cap) {
        int *p = realloc(m->pool, (size_t)cap * sizeof *p);
        if (!p) return false;
        m->pool = p;
        m->pool_cap = cap;
    }
    m->pool_n = (int)total;
    for (int f = 0; f < m->nf; f++)
        if (!m->fdead[f])
            for (int k = 0; k < 3; k++) {
                int v = m->f[3 * f + k];
                m->pool[m->vs[v] + m->vc[v]++] = f;
            }
    return true;
}

static bool vl_append(rm_mesh *m, int v, int f) {
    if (m->vc[v] == m->vcap[v]) {
        int nc = 2 * m->vcap[v] + 4;
        if (m->pool_n + nc > m->pool_cap) {
            long want = 2L * (m->pool_n + nc);
            if (want > (1L << 30)) return false;
            int *p = realloc(m->pool, (size_t)want * sizeof *p);
            if (!p) return false;
            m->pool = p;
            m->pool_cap = (int)want;
        }
        memcpy(m->pool + m->pool_n, m->pool + m->vs[v], (size_t)m->vc[v] * sizeof *m->pool);
        m->vs[v] = m->pool_n;
        m->vcap[v] = nc;
        m->pool_n += nc;
    }
    m->pool[m->vs[v] + m->vc[v]++] = f;
    return true;
}
static void vl_remove(rm_mesh *m, int v, int f) {
    int *L = m->pool + m->vs[v];
    for (int i = 0; i < m->vc[v]; i++)
        if (L[i] == f) {
            memmove(L + i, L + i + 1, (size_t)(m->vc[v] - i - 1) * sizeof *L);
            m->vc[v]--;
            return;
        }
}
static void vl_replace(rm_mesh *m, int v, int f, int g) {
    int *L = m->pool + m->vs[v];
    for (int i = 0; i < m->vc[v]; i++)
        if (L[i] == f) { L[i] = g; return; }
}

/* ring of v: neighbours and how many faces share each edge */
static int rm_ring(const rm_mesh *m, int v, int *nb, int *cnt) {
    int n = 0;
    for (int i = 0; i < m->vc[v]; i++) {
        const int32_t *F = m->f + 3 * m->pool[m->vs[v] + i];
        for (int k = 0; k < 3; k++) {
            int w = F[k];
            if (w == v) continue;
            int j = 0;
            while (j < n && nb[j] != w) j++;
            if (j == n) {
                if (n == RING_MAX) return -1;
                nb[n] = w;
                cnt[n] = 0;
                n++;
            }
            cnt[j]++;
        }
    }
    return n;
}

static void rm_update_boundary(rm_mesh *m) {
    int nb[RING_MAX], cnt[RING_MAX];
    for (int v = 0; v < m->nv; v++) {
        if (m->vdead[v]) continue;
        int n = rm_ring(m, v, nb, cnt);
        bool b = false;
        for (int i = 0; i < n; i++)
            if (cnt[i] == 1) b = true;
        m->bnd[v] = b;
        if (m->vc[v] == 0) m->vdead[v] = 1;
    }
}

static void face_normal(const rm_mesh *m, int a, int b, int c, const double *pa, double *n) {
    double e1[3], e2[3];
    const double *A = pa ? pa : m->p + 3 * a;
    hs__v3_sub(m->p + 3 * b, A, e1);
    hs__v3_sub(m->p + 3 * c, A, e2);
    hs__v3_cross(e1, e2, n);
}

static double unit_dot(const double *a, const double *b) {
    double na = hs__v3_norm(a), nb = hs__v3_norm(b);
    if (na <= 0 || nb <= 0) return -1;
    return hs__v3_dot(a, b) / (na * nb);
}


static double edge_len(const rm_mesh *m, int a, int b) {
    double d[3];
    hs__v3_sub(m->p + 3 * a, m->p + 3 * b, d);
    return hs__v3_norm(d);
}
static double target_at(const hs__remesh_params *prm, const rm_mesh *m, int a, int b) {
    (void)prm;
    return 0.5 * (m->L[a] + m->L[b]);
}

/* collect edges (each half-edge; duplicates are harmless) with a key */
static rm_edge *rm_edges(const rm_mesh *m, const hs__remesh_params *prm, int mode, int *ne) {
    rm_edge *e = hs__alloc((size_t)(3 * m->nf + 1), sizeof *e, "remesh buffer");
    if (!e) return NULL;
    int n = 0;
    for (int f = 0; f < m->nf; f++) {
        if (m->fdead[f]) continue;
        for (int k = 0; k < 3; k++) {
            int a = m->f[3 * f + k], b = m->f[3 * f + (k + 1) % 3];
            double r = edge_len(m, a, b) / target_at(prm, m, a, b);
            rm_edge x = {mode == 0 ? -r : (mode == 1 ? r : 0.0), a < b ? a : b, a < b ? b : a};
            if (mode == 0 && r <= 4.0 / 3.0) continue;
            if (mode == 1 && r >= 4.0 / 5.0) continue;
            if (mode == 2 && !(a < b)) continue;
            e[n++] = x;
        }
    }
    if (mode != 2 && n > 1) {
        /* stable bucket order by key (64 buckets over the key range): the
         * order only needs to be roughly shortest / longest first */
        double lo = e[0].key, hi = e[0].key;
        for (int i = 1; i < n; i++) {
            lo = fmin(lo, e[i].key);
            hi = fmax(hi, e[i].key);
        }
        enum { NB = 64 };
        int cnt[NB + 1] = {0};
        double sc = hi > lo ? (NB - 1e-9) / (hi - lo) : 0;
        for (int i = 0; i < n; i++) cnt[1 + (int)((e[i].key - lo) * sc)]++;
        for (int b = 0; b < NB; b++) cnt[b + 1] += cnt[b];
        rm_edge *s = hs__alloc((size_t)n, sizeof *s, "remesh buffer");
        if (!s) { free(e); return NULL; }
        for (int i = 0; i < n; i++) s[cnt[(int)((e[i].key - lo) * sc)]++] = e[i];
        free(e);
        e = s;
    }
    *ne = n;
    return e;
}

/* faces around both a and b */
static int shared_faces(const rm_mesh *m, int a, int b, int *out) {
    int n = 0;
    for (int i = 0; i < m->vc[a]; i++) {
        int f = m->pool[m->vs[a] + i];
        const int32_t *F = m->f + 3 * f;
        if (F[0] == b || F[1] == b || F[2] == b) {
            if (n < 3) out[n] = f;
            n++;
        }
    }
    return n;
}
static int third(const int32_t *F, int a, int b) {
    for (int k = 0; k < 3; k++)
        if (F[k] != a && F[k] != b) return F[k];
    return -1;
}

/* ---- split ------------------------------------------------------------- */
static int pass_split(rm_mesh *m, const hs__remesh_params *prm, bool *oom) {
    int ne;
    rm_edge *E = rm_edges(m, prm, 0, &ne);
    if (!E) { *oom = true; return 0; }
    int done = 0;
    for (int i = 0; i < ne; i++) {
        int a = E[i].a, b = E[i].b;
        int sf[3];
        int ns = shared_faces(m, a, b, sf);
        if (ns < 1 || ns > 2) continue;
        int opp[2];
        for (int s = 0; s < ns; s++) opp[s] = third(m->f + 3 * sf[s], a, b);
        if (!rm_reserve(m, m->nv + 1, m->nf + 2)) { *oom = true; break; }
        int v = m->nv++;
        for (int k = 0; k < 3; k++) m->p[3 * v + k] = 0.5 * (m->p[3 * a + k] + m->p[3 * b + k]);
        m->vdead[v] = 0;
        m->bnd[v] = ns == 1;
        m->vs[v] = 0; m->vc[v] = 0; m->vcap[v] = 0;
        if (ns == 1) m->p[3 * v + 1] = prm->y_plane;
        m->L[v] = prm->target_len(prm->ctx, m->p + 3 * v);
        for (int s = 0; s < ns; s++) {
            int32_t *F = m->f + 3 * sf[s];
            int g = m->nf++;
            int32_t *G = m->f + 3 * g;
            memcpy(G, F, 3 * sizeof *G);
            m->fdead[g] = 0;
            for (int k = 0; k < 3; k++) {
                if (F[k] == b) F[k] = v;
                if (G[k] == a) G[k] = v;
            }
            /* a keeps F; b trades F for G; the opposite vertex gains G; v has both */
            vl_replace(m, b, sf[s], g);
            if (!vl_append(m, opp[s], g) || !vl_append(m, v, sf[s]) || !vl_append(m, v, g)) {
                *oom = true;
                break;
            }
        }
        done++;
    }
    free(E);
    return done;
}

/* ---- collapse ---------------------------------------------------------- */
static int pass_collapse(rm_mesh *m, const hs__remesh_params *prm, double min_dot, int max_val) {
    int ne;
    rm_edge *E = rm_edges(m, prm, 1, &ne);
    if (!E) return -1;
    int done = 0;
    int na_[RING_MAX], ca_[RING_MAX], nb_[RING_MAX], cb_[RING_MAX];
    for (int i = 0; i < ne; i++) {
        int a = E[i].a, b = E[i].b;
        if (m->vdead[a] || m->vdead[b]) continue;
        if (edge_len(m, a, b) >= 0.8 * target_at(prm, m, a, b)) continue; /* stale entry */
        int sf[3];
        int ns = shared_faces(m, a, b, sf);
        if (ns < 1 || ns > 2) continue;
        bool edge_bnd = ns == 1;
        bool ba = m->bnd[a], bb = m->bnd[b];
        if (ba && bb && !edge_bnd) continue;
        int na = rm_ring(m, a, na_, ca_), nb = rm_ring(m, b, nb_, cb_);
        if (na < 0 || nb < 0) continue;
        bool ok = true;
        /* link condition */
        int common = 0;
        for (int j = 0; j < na; j++)
            for (int q = 0; q < nb; q++)
                if (na_[j] == nb_[q]) common++;
        if (common != ns) continue;
        for (int s = 0; s < ns; s++) {
            int o = third(m->f + 3 * sf[s], a, b);
            bool in_a = false, in_b = false;
            for (int j = 0; j < na; j++) in_a |= na_[j] == o;
            for (int q = 0; q < nb; q++) in_b |= nb_[q] == o;
            if (!in_a || !in_b) ok = false;
        }
        if (!ok) continue;
        /* the opposite vertices must keep valence >= 3 (>= 2 faces on the boundary) */
        for (int s = 0; s < ns && ok; s++) {
            int o = third(m->f + 3 * sf[s], a, b);
            int nfo = m->vc[o];
            if (nfo <= (m->bnd[o] ? 2 : 4)) ok = false;
        }
        if (!ok) continue;
        int keep = b, rem = a;
        double p[3];
        if (ba && !bb) { keep = a; rem = b; }
        if (ba != bb) {
            memcpy(p, m->p + 3 * keep, sizeof p);
        } else {
            for (int k = 0; k < 3; k++) p[k] = 0.5 * (m->p[3 * a + k] + m->p[3 * b + k]);
            if (ba) p[1] = prm->y_plane;
        }
        int val = na + nb - 2 - ns; /* ring size of the merged vertex */
        if (val > max_val) continue;
        double Lp = ba != bb ? m->L[keep] : prm->target_len(prm->ctx, p);
        /* new edges not too long */
        for (int j = 0; j < na && ok; j++) {
            int w = na_[j];
            double d[3];
            hs__v3_sub(m->p + 3 * w, p, d);
            if (hs__v3_norm(d) > 1.3 * 0.5 * (m->L[w] + Lp)) ok = false;
        }
        for (int j = 0; j < nb && ok; j++) {
            int w = nb_[j];
            double d[3];
            hs__v3_sub(m->p + 3 * w, p, d);
            if (hs__v3_norm(d) > 1.3 * 0.5 * (m->L[w] + Lp)) ok = false;
        }
        if (!ok) continue;
        /* normals of the surviving faces of a and b */
        for (int pass = 0; pass < 2 && ok; pass++) {
            int v = pass ? b : a, o = pass ? a : b;
            for (int j = 0; j < m->vc[v] && ok; j++) {
                const int32_t *F = m->f + 3 * m->pool[m->vs[v] + j];
                if (F[0] == o || F[1] == o || F[2] == o) continue;
                int k = F[0] == v ? 0 : (F[1] == v ? 1 : 2);
                int x = F[(k + 1) % 3], y = F[(k + 2) % 3];
                double n0[3], n1[3];
                face_normal(m, v, x, y, NULL, n0);
                face_normal(m, v, x, y, p, n1);
                double a1 = hs__v3_norm(n1);
                if (a1 < 1e-12 || unit_dot(n0, n1) < min_dot) ok = false;
                /* reject slivers: compare area with squared longest edge */
                double l1[3], l2[3], l3[3];
                hs__v3_sub(m->p + 3 * x, p, l1);
                hs__v3_sub(m->p + 3 * y, p, l2);
                hs__v3_sub(m->p + 3 * y, m->p + 3 * x, l3);
                double lm = fmax(hs__v3_dot(l1, l1), fmax(hs__v3_dot(l2, l2), hs__v3_dot(l3, l3)));
                if (a1 < 0.05 * lm) ok = false;
            }
        }
        if (!ok) continue;
        /* apply */
        bool oom = false;
        for (int j = 0; j < m->vc[rem]; j++) {
            int f = m->pool[m->vs[rem] + j];
            int32_t *F = m->f + 3 * f;
            if (F[0] == keep || F[1] == keep || F[2] == keep) {
                m->fdead[f] = 1;
                for (int k = 0; k < 3; k++)
                    if (F[k] != rem) vl_remove(m, F[k], f);
                continue;
            }
            for (int k = 0; k < 3; k++)
                if (F[k] == rem) F[k] = keep;
            if (!vl_append(m, keep, f)) oom = true;
        }
        m->vc[rem] = 0;
        if (oom) { free(E); return -1; }
        memcpy(m->p + 3 * keep, p, sizeof p);
        m->L[keep] = Lp;
        m->vdead[rem] = 1;
        done++;
    }
    free(E);
    return done;
}

/* ---- flip -------------------------------------------------------------- */
static int valence(const rm_mesh *m, int v) {
    int n = m->vc[v];
    return m->bnd[v] ? n + 1 : n;
}
static double tri_min_angle_cos(const double *a, const double *b, const double *c) {
    /* largest cosine among the three angles (smallest angle) */
    const double *P[3] = {a, b, c};
    double best = -1;
    for (int k = 0; k < 3; k++) {
        double u[3], w[3];
        hs__v3_sub(P[(k + 1) % 3], P[k], u);
        hs__v3_sub(P[(k + 2) % 3], P[k], w);
        double cs = unit_dot(u, w);
        if (cs > best) best = cs;
    }
    return best;
}

/* mode 0: towards valence 6/4; mode 1: improve the smallest angle (Delaunay-like) */
static int pass_flip(rm_mesh *m, const hs__remesh_params *prm, int mode) {
    int ne;
    rm_edge *E = rm_edges(m, prm, 2, &ne);
    if (!E) return -1;
    int done = 0;
    for (int i = 0; i < ne; i++) {
        int lo = E[i].a, hi = E[i].b;
        int sf[3];
        if (shared_faces(m, lo, hi, sf) != 2) continue;
        int32_t *F1 = m->f + 3 * sf[0], *F2 = m->f + 3 * sf[1];
        int a = lo, b = hi;
        bool fwd = false;
        for (int k = 0; k < 3; k++)
            if (F1[k] == lo && F1[(k + 1) % 3] == hi) fwd = true;
        if (!fwd) { a = hi; b = lo; }
        int c = third(F1, a, b), d = third(F2, a, b);
        if (c == d) continue;
        bool adj = false;
        for (int j = 0; j < m->vc[c]; j++) {
            const int32_t *F = m->f + 3 * m->pool[m->vs[c] + j];
            if (F[0] == d || F[1] == d || F[2] == d) adj = true;
        }
        if (adj) continue;
        int va = valence(m, a), vb = valence(m, b), vc = valence(m, c), vd = valence(m, d);
        int ta = m->bnd[a] ? 4 : 6, tb = m->bnd[b] ? 4 : 6, tc = m->bnd[c] ? 4 : 6, td = m->bnd[d] ? 4 : 6;
        int before = abs(va - ta) + abs(vb - tb) + abs(vc - tc) + abs(vd - td);
        int after = abs(va - 1 - ta) + abs(vb - 1 - tb) + abs(vc + 1 - tc) + abs(vd + 1 - td);
        if (va - 1 < (m->bnd[a] ? 3 : 4) || vb - 1 < (m->bnd[b] ? 3 : 4)) continue;
        const double *A = m->p + 3 * a, *B = m->p + 3 * b, *C = m->p + 3 * c, *D = m->p + 3 * d;
        double cos_old = fmax(tri_min_angle_cos(A, B, C), tri_min_angle_cos(B, A, D));
        double cos_new = fmax(tri_min_angle_cos(A, D, C), tri_min_angle_cos(D, B, C));
        if (mode == 0) {
            if (after >= before) continue;
            if (cos_new > fmax(cos_old, 0.940)) continue; /* do not create angles < 20 deg */
        } else {
            if (after > before + 1) continue;
            if (!(cos_new < cos_old - 1e-3)) continue;
        }
        double n1[3], n2[3], o1[3], o2[3], on[3];
        face_normal(m, a, d, c, NULL, n1);
        face_normal(m, d, b, c, NULL, n2);
        face_normal(m, a, b, c, NULL, o1);
        face_normal(m, b, a, d, NULL, o2);
        double u1 = hs__v3_norm(o1), u2 = hs__v3_norm(o2);
        if (u1 <= 0 || u2 <= 0) continue;
        for (int k = 0; k < 3; k++) on[k] = o1[k] / u1 + o2[k] / u2;
        if (unit_dot(n1, on) < 0.5 || unit_dot(n2, on) < 0.5 || unit_dot(n1, n2) < 0.4) continue;
        F1[0] = a; F1[1] = d; F1[2] = c;
        F2[0] = d; F2[1] = b; F2[2] = c;
        vl_remove(m, a, sf[1]);
        vl_remove(m, b, sf[0]);
        if (!vl_append(m, c, sf[1]) || !vl_append(m, d, sf[0])) { free(E); return -1; }
        done++;
    }
    free(E);
    return done;
}

/* ---- relaxation -------------------------------------------------------- */
void hs__remesh_project(const hs__remesh_params *prm, double p[3], bool on_plane) {
    for (int it = 0; it < 5; it++) {
        double f = prm->eval(prm->ctx, p);
        if (fabs(f) < 1e-4 * prm->tolerance_scale) return;
        double g[3];
        prm->eval_grad(prm->ctx, p, g);
        if (on_plane) g[1] = 0;
        double gg = hs__v3_dot(g, g);
        if (!(gg > 1e-18)) return;
        double s = f / gg;
        for (int k = 0; k < 3; k++) p[k] -= s * g[k];
        if (on_plane) p[1] = prm->y_plane;
    }
}

static bool relax(rm_mesh *m, const hs__remesh_params *prm, double lambda, bool project) {
    double *np = hs__alloc((size_t)m->nv * 3, sizeof *np, "remesh buffer");
    double *vn = hs__calloc((size_t)m->nv * 3, sizeof *vn, "remesh buffer");
    if (!np || !vn) { free(np); free(vn); return false; }
    for (int f = 0; f < m->nf; f++) {
        if (m->fdead[f]) continue;
        double n[3];
        const int32_t *F = m->f + 3 * f;
        face_normal(m, F[0], F[1], F[2], NULL, n);
        for (int k = 0; k < 3; k++) hs__v3_add(vn + 3 * F[k], n, vn + 3 * F[k]);
    }
    int nb[RING_MAX], cnt[RING_MAX];
    for (int v = 0; v < m->nv; v++) {
        double *q = np + 3 * v;
        memcpy(q, m->p + 3 * v, 3 * sizeof *q);
        if (m->vdead[v]) continue;
        int n = rm_ring(m, v, nb, cnt);
        if (n <= 0) continue;
        double c[3] = {0, 0, 0}, wsum = 0;
        for (int j = 0; j < n; j++) {
            if (m->bnd[v] && cnt[j] != 1) continue;
            /* weight neighbours by the inverse target length: uniform spacing in the metric */
            double w = 1.0 / m->L[nb[j]];
            for (int k = 0; k < 3; k++) c[k] += w * m->p[3 * nb[j] + k];
            wsum += w;
        }
        if (wsum <= 0) continue;
        for (int k = 0; k < 3; k++) c[k] = c[k] / wsum - m->p[3 * v + k];
        if (m->bnd[v]) {
            c[1] = 0;
        } else {
            double nn = hs__v3_norm(vn + 3 * v);
            if (nn > 0) {
                double t = hs__v3_dot(c, vn + 3 * v) / (nn * nn);
                for (int k = 0; k < 3; k++) c[k] -= t * vn[3 * v + k];
            }
        }
        for (int k = 0; k < 3; k++) q[k] += lambda * c[k];
        if (project) hs__remesh_project(prm, q, m->bnd[v]);
        if (m->bnd[v]) q[1] = prm->y_plane;
    }
    memcpy(m->p, np, (size_t)m->nv * 3 * sizeof *np);
    for (int v = 0; v < m->nv; v++)
        if (!m->vdead[v]) m->L[v] = prm->target_len(prm->ctx, m->p + 3 * v);
    free(np);
    free(vn);
    return true;
}

/* remove dead faces / vertices */
static bool rm_compact(rm_mesh *m) {
    int *map = hs__alloc((size_t)(m->nv + 1), sizeof *map, "remesh buffer");
    if (!map) return false;
    for (int v = 0; v < m->nv; v++) map[v] = -1;
    int nf = 0;
    for (int f = 0; f < m->nf; f++) {
        if (m->fdead[f]) continue;
        memmove(m->f + 3 * nf, m->f + 3 * f, 3 * sizeof *m->f);
        m->fdead[nf] = 0;
        nf++;
    }
    m->nf = nf;
    int nv = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int v = m->f[3 * f + k];
            if (map[v] < 0) map[v] = -2;
        }
    for (int v = 0; v < m->nv; v++)
        if (map[v] == -2) {
            map[v] = nv;
            memmove(m->p + 3 * nv, m->p + 3 * v, 3 * sizeof *m->p);
            m->bnd[nv] = m->bnd[v];
            m->L[nv] = m->L[v];
            m->vdead[nv] = 0;
            nv++;
        }
    for (int i = 0; i < 3 * nf; i++) m->f[i] = map[m->f[i]];
    m->nv = nv;
    free(map);
    return true;
}

#define RM_TRY(cond)                                                                               \
    do {                                                                                           \
        if (!(cond)) goto oom;                                                                     \
    } while (0)


hs_status hs__remesh(const hs__remesh_params *prm, double **verts, int *nv, int32_t **faces, int *nf) {
    if (!prm || !prm->eval || !prm->eval_grad || !(prm->tolerance_scale > 0) || !prm->target_len || !verts || !nv || !faces || !nf || !*verts ||
        !*faces || *nv <= 0 || *nf <= 0)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__remesh: bad arguments");
    rm_mesh m = {0};
    RM_TRY(rm_reserve(&m, *nv, *nf));
    memcpy(m.p, *verts, (size_t)*nv * 3 * sizeof *m.p);
    memcpy(m.f, *faces, (size_t)*nf * 3 * sizeof *m.f);
    m.nv = *nv;
    m.nf = *nf;
    memset(m.vdead, 0, (size_t)m.nv);
    memset(m.fdead, 0, (size_t)m.nf);
    for (int v = 0; v < m.nv; v++) m.L[v] = prm->target_len(prm->ctx, m.p + 3 * v);
    RM_TRY(rm_build(&m));
    rm_update_boundary(&m);

    /* coarsen the extraction mesh first (it is far finer than the target) */
    for (int it = 0; it < 60; it++) {
        int c = pass_collapse(&m, prm, 0.2, 14);
        RM_TRY(c >= 0);
        if (c == 0) break;
        if (c < m.nf / 50) {
            /* once the mesh is near its size: compact, improve valences, smooth */
            RM_TRY(rm_compact(&m));
            RM_TRY(rm_build(&m));
            RM_TRY(pass_flip(&m, prm, 0) >= 0);
            RM_TRY(relax(&m, prm, 0.5, false));
        }
    }
    RM_TRY(rm_compact(&m));
    RM_TRY(rm_build(&m));
    rm_update_boundary(&m);
    for (int it = 0; it < prm->iterations; it++) {
        bool oom = false;
        for (int s = 0; s < 4; s++) {
                int n = pass_split(&m, prm, &oom);
            RM_TRY(!oom);
            if (n == 0) break;
        }
        for (int s = 0; s < 12; s++) {
                int n = pass_collapse(&m, prm, 0.5, 9);
            RM_TRY(n >= 0);
            if (n == 0) break;
        }
        for (int s = 0; s < 6; s++) {
                int n = pass_flip(&m, prm, 0);
            RM_TRY(n >= 0);
            if (n == 0) break;
        }
        RM_TRY(rm_compact(&m));
        RM_TRY(rm_build(&m));
        for (int r = 0; r < 2; r++) RM_TRY(relax(&m, prm, 0.6, true));
    }
    /* final quality: angle-improving flips and relaxation */
    for (int r = 0; r < 4; r++) {
        for (int s = 0; s < 4; s++) {
                int n = pass_flip(&m, prm, 1);
            RM_TRY(n >= 0);
            if (n == 0) break;
        }
        RM_TRY(rm_build(&m));
        RM_TRY(relax(&m, prm, 0.5, true));
    }
    RM_TRY(rm_compact(&m));

    double *ov = hs__alloc((size_t)m.nv * 3, sizeof *ov, "remesh vertices");
    int32_t *of = hs__alloc((size_t)m.nf * 3, sizeof *of, "remesh faces");
    if (!ov || !of) {
        free(ov); free(of); rm_free(&m);
        return HS_ERR_NO_MEMORY;
    }
    memcpy(ov, m.p, (size_t)m.nv * 3 * sizeof *ov);
    memcpy(of, m.f, (size_t)m.nf * 3 * sizeof *of);
    free(*verts);
    free(*faces);
    *verts = ov; *nv = m.nv;
    *faces = of; *nf = m.nf;
    rm_free(&m);
    return HS_OK;
oom:
    rm_free(&m);
    return hs__error(HS_ERR_NO_MEMORY, "hs__remesh: out of memory");
}
