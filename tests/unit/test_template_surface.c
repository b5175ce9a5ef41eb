/*
 * test_template_surface.c — the template hand as a model: its posed limit
 * surface (derivatives against finite differences on every face, including
 * the Gregory corners next to its extraordinary vertices), pose Jacobians on
 * the real rig, walking and closest points on the hand.
 */
#include "evaluate.h"
#include "pose.h"
#include "surface.h"
#include "test_models.h"
#include "topology.h"

static hs_model *tmpl;
static double *Pposed; /* a posed control mesh */

static void setup(void) {
    CHECK_OK(hs_model_create_template(&tmpl));
    if (!tmpl) exit(1);
    Pposed = malloc(sizeof(double) * 3 * tmpl->nv);
    double theta[HS__MAX_DOFS] = {0}, beta[1] = {1};
    tu_rng rng = {2024};
    tm_random_pose(tmpl, &rng, theta);
    for (int d = 6; d < tmpl->ndof; d++) theta[d] *= 0.6; /* a moderate pose */
    CHECK_OK(hs_model_pose(tmpl, beta, 1, theta, tmpl->ndof, Pposed, 3 * (size_t)tmpl->nv, NULL, 0));
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void eval(const hs_surface *s, int f, double a, double b, double *p, double *pa, double *pb) {
    hs__surface_eval1(s, Pposed, f, a, b, p, pa, pb);
}

/* Derivative stencils against central differences (step 1e-6 in the
 * parameter, well inside the triangle). */
static void test_limit_derivatives_on_template(void) {
    hs_surface *s = NULL;
    CHECK_OK(hs_surface_create(tmpl, &s));
    if (!s) return;
    /* valence of each vertex: faces around it */
    int *val = calloc((size_t)tmpl->nv, sizeof(int));
    for (int i = 0; i < 3 * tmpl->nf; i++) val[tmpl->faces[i]]++;
    tu_rng rng = {77};
    const double h = 1e-6;
    double worst = 0, worst_corner = 0;
    int n_irregular = 0;
    for (int f = 0; f < tmpl->nf; f++) {
        const int32_t *t = &tmpl->faces[3 * f];
        int irregular = -1;
        for (int c = 0; c < 3; c++)
            if (val[t[c]] != 6) irregular = c; /* boundary vertices count as irregular too */
        n_irregular += irregular >= 0;
        int npts = irregular >= 0 ? 10 : 2;
        for (int k = 0; k < npts; k++) {
            double a, b;
            if (irregular >= 0 && k < 6) {
                /* inside the corner region of the extraordinary corner */
                double dist = (k < 3 ? 0.004 : 0.012) * (0.5 + tu_uniform(&rng));
                double mix = 0.2 + 0.6 * tu_uniform(&rng);
                double da = dist * mix, db = dist * (1 - mix);
                if (irregular == 0) { a = da; b = db; }
                else if (irregular == 1) { a = 1 - da - db; b = db; }
                else { a = da; b = 1 - da - db; }
            } else {
                a = 0.05 + 0.9 * tu_uniform(&rng);
                b = (1 - a) * (0.05 + 0.9 * tu_uniform(&rng));
            }
            if (a - h < 0 || b - h < 0 || a + b + 2 * h > 1) continue;
            /* A Gregory corner patch meets its neighbours with tangent-plane
             * (G1), not parametric (C1), continuity: across that seam the
             * derivative jumps, and a difference quotient straddling it
             * measures neither side. Stay 4 steps off the seam. */
            const double g = 1.0 / 64;
            if (irregular >= 0 && (fabs(a + b - g) < 4 * h || fabs(a - (1 - g)) < 4 * h || fabs(b - (1 - g)) < 4 * h))
                continue;
            double p[3], pa[3], pb[3], q1[3], q2[3], fa[3], fb[3];
            eval(s, f, a, b, p, pa, pb);
            eval(s, f, a + h, b, q1, NULL, NULL); eval(s, f, a - h, b, q2, NULL, NULL);
            for (int e = 0; e < 3; e++) fa[e] = (q1[e] - q2[e]) / (2 * h);
            eval(s, f, a, b + h, q1, NULL, NULL); eval(s, f, a, b - h, q2, NULL, NULL);
            for (int e = 0; e < 3; e++) fb[e] = (q1[e] - q2[e]) / (2 * h);
            double ea = 0, eb = 0, na = 0, nb = 0;
            for (int e = 0; e < 3; e++) {
                ea += (fa[e] - pa[e]) * (fa[e] - pa[e]); na += pa[e] * pa[e];
                eb += (fb[e] - pb[e]) * (fb[e] - pb[e]); nb += pb[e] * pb[e];
            }
            double err = fmax(sqrt(ea / na), sqrt(eb / nb));
            if (irregular >= 0 && k < 6) worst_corner = fmax(worst_corner, err);
            else worst = fmax(worst, err);
            CHECKF(err <= 1e-6, "face %d (a, b) = (%.6f, %.6f): relative error %.3g", f, a, b, err);
        }
    }
    fprintf(stderr, "  %d of %d faces touch an extraordinary or boundary vertex; worst relative derivative "
                    "error %.3g (interior points), %.3g (corner regions)\n",
            n_irregular, tmpl->nf, worst, worst_corner);
    CHECK(n_irregular > 50);
    free(val);
    hs_surface_destroy(s);
}

/* The pose Jacobians hold on the real rig too (4-influence weights, the
 * template's joints and frames). */
static void test_pose_jacobian_on_template(void) {
    tu_rng rng = {31};
    double theta[HS__MAX_DOFS], L[75], J[3 * HS__MAX_DOFS];
    double *V = malloc(sizeof(double) * 3 * tmpl->nv);
    double beta[1] = {1}, worst = 0;
    hs__shape_eval(tmpl, beta, V, L);
    for (int trial = 0; trial < 40; trial++) {
        tm_random_pose(tmpl, &rng, theta);
        int v = (int)(tu_uniform(&rng) * tmpl->nv);
        hs__fk fk;
        hs__fk_compute(tmpl, L, theta, &fk);
        hs__lbs_jac_theta(tmpl, &fk, L, theta, v, &V[3 * v], J);
        for (int d = 0; d < tmpl->ndof; d++) {
            double p1[3], p2[3], t0 = theta[d], h = 1e-6, e = 0, n = 0;
            theta[d] = t0 + h; hs__fk_compute(tmpl, L, theta, &fk); hs__lbs_vertex(tmpl, &fk, L, v, &V[3 * v], p1);
            theta[d] = t0 - h; hs__fk_compute(tmpl, L, theta, &fk); hs__lbs_vertex(tmpl, &fk, L, v, &V[3 * v], p2);
            theta[d] = t0;
            for (int c = 0; c < 3; c++) {
                double fd = (p1[c] - p2[c]) / (2 * h), a = J[c * tmpl->ndof + d];
                e += (fd - a) * (fd - a); n += a * a;
            }
            double rel = sqrt(e) / fmax(sqrt(n), 1e-3);
            worst = fmax(worst, rel);
            CHECKF(rel <= 1e-6, "vertex %d dof %s: %.3g", v, tmpl->dofs[d].name, rel);
        }
    }
    fprintf(stderr, "  theta Jacobian on the template: worst relative error %.3g\n", worst);
    free(V);
}

/* Walking a small step across edges of the posed hand agrees with the
 * first-order prediction S(u) + J step to second order. */
static void test_walk_on_template(void) {
    hs_surface *s = NULL;
    CHECK_OK(hs_surface_create(tmpl, &s));
    if (!s) return;
    tu_rng rng = {5};
    int crossed = 0, nr = 0;
    double ratios[2000];
    for (int i = 0; i < 2000; i++) {
        int32_t f = (int32_t)(tu_uniform(&rng) * tmpl->nf);
        double ab[2] = {tu_uniform(&rng) * 0.5, tu_uniform(&rng) * 0.5};
        double step[2] = {0.6 * (tu_uniform(&rng) - 0.5), 0.6 * (tu_uniform(&rng) - 0.5)};
        double p0[3], pa[3], pb[3];
        eval(s, f, ab[0], ab[1], p0, pa, pb);
        double err[2];
        int stopped = 0;
        for (int lvl = 0; lvl < 2; lvl++) {
            double hh = lvl ? 0.5 : 1.0, st[2] = {hh * step[0], hh * step[1]}, u[2] = {ab[0], ab[1]}, out[2], q[3];
            int32_t g = f;
            int n = hs__surface_walk1(s, Pposed, &g, u, st, out);
            if (lvl == 0 && n > 0) crossed++;
            if (n < 0) stopped = 1; /* at the wrist boundary: cut short, not comparable */
            eval(s, g, u[0], u[1], q, NULL, NULL);
            double e = 0;
            for (int c = 0; c < 3; c++) {
                double pred = p0[c] + pa[c] * st[0] + pb[c] * st[1];
                e += (q[c] - pred) * (q[c] - pred);
            }
            err[lvl] = sqrt(e);
            CHECK(g >= 0 && g < tmpl->nf && u[0] >= 0 && u[1] >= 0 && u[0] + u[1] <= 1 + 1e-12);
        }
        /* second order: halving the step quarters the error (allow slack) */
        if (!stopped && err[0] > 1e-7) ratios[nr++] = err[1] / err[0];
    }
    /* Second order in general: halving the step quarters the error. Paths
     * that pass very close to an extraordinary vertex are the exception: the
     * Loop parameterization is singular there (its derivatives scale like a
     * power of the distance set by the subdominant eigenvalue), so their
     * error shrinks more slowly; hence quantiles, not the worst case. */
    qsort(ratios, (size_t)nr, sizeof(double), cmp_double);
    double med = ratios[nr / 2], q95 = ratios[(int)(0.95 * nr)];
    fprintf(stderr, "  %d walks crossed edges; error ratio at half step: median %.3f, 95th pct %.3f, worst %.3f "
                    "(0.25 = second order)\n", crossed, med, q95, ratios[nr - 1]);
    CHECK(crossed > 200);
    CHECKF(med < 0.3 && q95 < 0.5, "walk error does not shrink quadratically (median %.3f, 95th %.3f)", med, q95);
    hs_surface_destroy(s);
}

/* Signed distances (the bias measure of bench_learn): points pushed 0.4 mm
 * along Sa x Sb come out at +0.4 mm, pulled in at -0.4 mm, and Sa x Sb
 * points outwards: the divergence theorem's volume, (1/3) the integral of
 * (x - c) . n dA, estimated from the samples, is positive. */
static void test_signed_distances_on_template(void) {
    hs_surface *s = NULL;
    CHECK_OK(hs_surface_create(tmpl, &s));
    if (!s) return;
    enum { N = 400 };
    double *x = malloc(sizeof(double) * 3 * N), *d = malloc(sizeof(double) * N), *want = malloc(sizeof(double) * N);
    double c[3] = {0, 0, 0}, flux = 0;
    for (int i = 0; i < tmpl->nv; i++)
        for (int k = 0; k < 3; k++) c[k] += Pposed[3 * i + k] / tmpl->nv;
    tu_rng rng = {77};
    for (int i = 0; i < N; i++) {
        int32_t f = (int32_t)(tu_uniform(&rng) * tmpl->nf);
        double a = tu_uniform(&rng), b = tu_uniform(&rng);
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        double q[3], Sa[3], Sb[3];
        eval(s, f, a, b, q, Sa, Sb);
        double n[3] = {Sa[1] * Sb[2] - Sa[2] * Sb[1], Sa[2] * Sb[0] - Sa[0] * Sb[2], Sa[0] * Sb[1] - Sa[1] * Sb[0]};
        double ln = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        want[i] = (i % 2 ? 1 : -1) * 0.0004;
        for (int k = 0; k < 3; k++) x[3 * i + k] = q[k] + want[i] * n[k] / ln;
        flux += (q[0] - c[0]) * n[0] + (q[1] - c[1]) * n[1] + (q[2] - c[2]) * n[2]; /* |n| = dA / (da db) */
    }
    CHECK_OK(hs__surface_signed_distances(s, Pposed, 3 * (size_t)tmpl->nv, x, N, d));
    int off = 0;
    for (int i = 0; i < N; i++)
        if (fabs(d[i] - want[i]) > 1e-6) off++;
    CHECKF(off <= N / 100, "%d of %d signed distances are not the offset", off, N);
    /* the hand's volume, (1/3) sum * (faces * 1/2 parameter area) / N: ~0.3 litre */
    double vol = flux / 3 * tmpl->nf * 0.5 / N;
    CHECKF(vol > 1e-4 && vol < 1e-3, "the volume by Sa x Sb is %g m^3: the normals are not outward", vol);
    free(x); free(d); free(want);
    hs_surface_destroy(s);
}

int main(void) {
    setup();
    RUN(test_limit_derivatives_on_template);
    RUN(test_pose_jacobian_on_template);
    RUN(test_walk_on_template);
    RUN(test_signed_distances_on_template);
    free(Pposed);
    hs_model_destroy(tmpl);
    return test_summary();
}
