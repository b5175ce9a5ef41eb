/*
 * limit_surface.cpp — the adapter over OpenSubdiv (Bfr): the Loop limit
 * surface of one triangle topology as stencils on base control points.
 *
 * The only file of the library that includes OpenSubdiv. Every entry point is
 * extern "C", catches every exception, and is only reached with a topology
 * that hs__topology_create has already validated (manifold, consistent
 * orientation, indices in range), so OpenSubdiv never meets input it could
 * assert on. OpenSubdiv's error and warning callbacks are installed once:
 * they record the message (thread-local) instead of printing it.
 *
 * One Bfr::Surface per face is built at creation and kept; the factory (whose
 * cache is not thread-safe) is dropped afterwards, so evaluation on a const
 * handle is thread-safe.
 *
 * Exact derivatives. Bfr approximates an irregular face (one with an
 * extraordinary or irregular boundary vertex) by a tree of patches refined
 * towards each irregular corner down to the approximation level L
 * (kLevel = 6); the sub-triangle of parameter size 2^-L at such a corner
 * is a Gregory triangle. This Debian build lacks
 * OPENSUBDIV_GREGORY_EVAL_TRUE_DERIVATIVES, so Bfr's derivative weights of a
 * Gregory triangle are not the derivatives of its point weights (errors up
 * to 2.4 % measured). In those corner regions — a + b <= 2^-L at corner 0,
 * a >= 1 - 2^-L at corner 1, b >= 1 - 2^-L at corner 2, of every face Bfr
 * does not represent by one regular patch — the derivative stencils are
 * computed here by differencing the point stencil: central differences
 * extrapolated to fourth order (Richardson), with a step of 1/16 of the
 * distance to the triangle's border clamped to [2^-30, 2^-20], or a
 * second-order one-sided formula along directions pointing into the
 * triangle where a central one would leave it (points within a step of the
 * border). Cost: 9 point stencils instead of one, on 3 * 2^-13 of an
 * irregular face's area.
 *
 * Accuracy (relative to max(|Sa|, |Sb|), against finite differences of the
 * point, tests/unit/test_surface.c): outside the corner regions, exact
 * (< 1e-8, the test's own error); inside, < 3e-7 at 1e-5 or more from the
 * corner vertex, < 1e-6 at 1e-7 or more (valence 3: 1.7e-6 at 1e-6, where
 * the derivatives themselves shrink), growing to ~1e-4 at 1e-9 from the
 * vertex, where round-off limits any difference quotient. Limit points match
 * 6 levels of uniform refinement to ~2e-8 x the bounding-box diagonal
 * (tests/unit/test_limit_refine.cpp).
 */
#include "internal.h"
#include "topology.h"

#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/far/error.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>
#include <vector>

using namespace OpenSubdiv::OPENSUBDIV_VERSION;

namespace {

constexpr int kLevel = 6;             /* Bfr approximation level (smooth and sharp) */
constexpr int kMaxCV = HS__LIMIT_MAX_CV; /* control points per face we accept */
/* difference steps in the Gregory corners: border distance / 16, clamped */
constexpr double kFdStepMax = 1.0 / 1048576.0;    /* 2^-20 */
constexpr double kFdStepMin = 1.0 / 1073741824.0; /* 2^-30 */

thread_local char t_osd_msg[512];

void osd_error(Far::ErrorType, const char *message) {
    std::snprintf(t_osd_msg, sizeof t_osd_msg, "%s", message ? message : "(no message)");
}
void osd_warning(const char *) {}

void install_callbacks() {
    static std::once_flag once;
    std::call_once(once, [] {
        Far::SetErrorCallback(osd_error);
        Far::SetWarningCallback(osd_warning);
    });
}

} // namespace

struct hs__limit {
    int nf = 0;
    int max_cv = 0;
    double corner = 0;                   /* 2^-L: parameter size of the Gregory corner regions */
    std::vector<Bfr::Surface<double>> surf; /* one per face */
    std::vector<int32_t> cv_off;         /* nf+1 */
    std::vector<int32_t> cv_idx;         /* control-point (base vertex) indices, per face */
    std::vector<uint8_t> fd_corners;     /* per face: bit c set = corner c region uses differences */
};

extern "C" {

hs_status hs__limit_create(const hs__topology *topo, hs__limit **out) {
    if (!topo || !out) return hs__error(HS_ERR_INTERNAL, "hs__limit_create: NULL argument");
    install_callbacks();
    try {
        t_osd_msg[0] = '\0';
        std::unique_ptr<hs__limit> lim(new hs__limit);
        const int nf = topo->nf;
        std::vector<int> vpf((size_t)nf, 3);
        Far::TopologyDescriptor desc;
        desc.numVertices = topo->nv;
        desc.numFaces = nf;
        desc.numVertsPerFace = vpf.data();
        desc.vertIndicesPerFace = topo->faces;

        Sdc::Options sdc;
        sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
        typedef Far::TopologyRefinerFactory<Far::TopologyDescriptor> RefinerFactory;
        std::unique_ptr<Far::TopologyRefiner> refiner(
            RefinerFactory::Create(desc, RefinerFactory::Options(Sdc::SCHEME_LOOP, sdc)));
        if (!refiner)
            return hs__error(HS_ERR_UNSUPPORTED, "hs_surface_create: OpenSubdiv rejected the topology: %s",
                             t_osd_msg[0] ? t_osd_msg : "(no message)");

        Bfr::RefinerSurfaceFactory<>::Options fopt;
        fopt.SetApproxLevelSmooth(kLevel);
        fopt.SetApproxLevelSharp(kLevel);
        Bfr::RefinerSurfaceFactory<> factory(*refiner, fopt);

        lim->nf = nf;
        lim->corner = std::ldexp(1.0, -kLevel);
        lim->surf.resize((size_t)nf);
        lim->cv_off.resize((size_t)nf + 1);
        lim->fd_corners.assign((size_t)nf, 0);
        lim->cv_off[0] = 0;
        for (int f = 0; f < nf; f++) {
            Bfr::Surface<double> &s = lim->surf[(size_t)f];
            if (!factory.InitVertexSurface(f, &s) || !s.IsValid())
                return hs__error(HS_ERR_UNSUPPORTED,
                                 "hs_surface_create: OpenSubdiv could not build the limit surface "
                                 "of face %d%s%s",
                                 f, t_osd_msg[0] ? ": " : "", t_osd_msg);
            int n = s.GetNumControlPoints();
            if (n < 3 || n > kMaxCV)
                return hs__error(HS_ERR_UNSUPPORTED,
                                 "hs_surface_create: face %d's limit surface depends on %d control "
                                 "points (at most %d are supported: a vertex valence is too high)",
                                 f, n, kMaxCV);
            if (n > lim->max_cv) lim->max_cv = n;
            if ((int64_t)lim->cv_off[(size_t)f] + n > INT32_MAX)
                return hs__error(HS_ERR_UNSUPPORTED, "hs_surface_create: %d faces need more than "
                                 "2^31 stencil entries", nf);
            lim->cv_off[(size_t)f + 1] = lim->cv_off[(size_t)f] + n;
            /* Every corner of an irregular face gets the differenced
             * derivatives (only corners at irregular vertices hold Gregory
             * patches, but marking all three is cheap: 3 * 2^-13 of the
             * face's area). */
            if (!s.IsRegular()) lim->fd_corners[(size_t)f] = 7;
        }
        lim->cv_idx.resize((size_t)lim->cv_off[(size_t)nf]);
        for (int f = 0; f < nf; f++)
            lim->surf[(size_t)f].GetControlPointIndices(&lim->cv_idx[(size_t)lim->cv_off[(size_t)f]]);
        *out = lim.release();
        return HS_OK;
    } catch (const std::bad_alloc &) {
        return hs__error(HS_ERR_NO_MEMORY, "hs_surface_create: out of memory building the limit surface");
    } catch (const std::exception &e) {
        return hs__error(HS_ERR_INTERNAL, "hs_surface_create: OpenSubdiv failed: %s", e.what());
    } catch (...) {
        return hs__error(HS_ERR_INTERNAL, "hs_surface_create: OpenSubdiv failed (unknown exception)");
    }
}

void hs__limit_destroy(hs__limit *lim) { delete lim; }

int hs__limit_max_stencil(const hs__limit *lim) { return lim ? lim->max_cv : 0; }

int hs__limit_num_faces(const hs__limit *lim) { return lim ? lim->nf : 0; }

bool hs__limit_face_regular(const hs__limit *lim, int face) {
    return lim->surf[(size_t)face].IsRegular();
}

const int32_t *hs__limit_face_points(const hs__limit *lim, int face, int *count) {
    *count = lim->cv_off[(size_t)face + 1] - lim->cv_off[(size_t)face];
    return &lim->cv_idx[(size_t)lim->cv_off[(size_t)face]];
}

/* Which Gregory corner region (0..2) of face `face` holds (a, b), or -1. */
static int fd_region(const hs__limit *lim, int face, double a, double b) {
    unsigned bits = lim->fd_corners[(size_t)face];
    if (!bits) return -1;
    const double s = lim->corner * (1.0 + 1e-6);
    if ((bits & 1u) && a + b <= s) return 0;
    if ((bits & 2u) && a >= 1.0 - s) return 1;
    if ((bits & 4u) && b >= 1.0 - s) return 2;
    return -1;
}

static inline bool inside(double a, double b) { return a >= 0 && b >= 0 && a + b <= 1.0; }

/* Derivative of the point stencil along direction d at (a, b), step h:
 * central differences extrapolated to fourth order (Richardson) when both
 * points are in the triangle, else a second-order forward formula (d points
 * into the triangle from the corner, so forward points are inside). */
static void fd_dir(const Bfr::Surface<double> &s, int n, double a, double b, const double d[2],
                   double h, double *out, double *t1, double *t2) {
    double p1[2] = {a + h * d[0], b + h * d[1]}, m1[2] = {a - h * d[0], b - h * d[1]};
    if (inside(p1[0], p1[1]) && inside(m1[0], m1[1])) {
        double p2[2] = {a + 0.5 * h * d[0], b + 0.5 * h * d[1]};
        double m2[2] = {a - 0.5 * h * d[0], b - 0.5 * h * d[1]};
        s.EvaluateStencil(p1, t1);
        s.EvaluateStencil(m1, t2);
        for (int i = 0; i < n; i++) out[i] = -(t1[i] - t2[i]) / (6 * h); /* -D(h)/3 */
        s.EvaluateStencil(p2, t1);
        s.EvaluateStencil(m2, t2);
        for (int i = 0; i < n; i++) out[i] += 4 * (t1[i] - t2[i]) / (3 * h); /* + 4 D(h/2)/3 */
        return;
    }
    double p2[2] = {a + 2 * h * d[0], b + 2 * h * d[1]}, p0[2] = {a, b};
    s.EvaluateStencil(p0, out);
    s.EvaluateStencil(p1, t1);
    s.EvaluateStencil(p2, t2);
    for (int i = 0; i < n; i++) out[i] = (-3 * out[i] + 4 * t1[i] - t2[i]) / (2 * h);
}

int hs__limit_stencil(const hs__limit *lim, int face, double a, double b, int32_t *idx, double *w,
                      double *wa, double *wb) {
    const Bfr::Surface<double> &s = lim->surf[(size_t)face];
    int n;
    const int32_t *cv = hs__limit_face_points(lim, face, &n);
    std::memcpy(idx, cv, (size_t)n * sizeof *idx);
    const double uv[2] = {a, b};
    if (!wa && !wb) {
        s.EvaluateStencil(uv, w);
        return n;
    }
    int region = fd_region(lim, face, a, b);
    if (region < 0) {
        if (wa && wb) {
            s.EvaluateStencil(uv, w, wa, wb);
        } else {
            double tmp[kMaxCV];
            s.EvaluateStencil(uv, w, wa ? wa : tmp, wb ? wb : tmp);
        }
        return n;
    }
    /* Gregory corner: derivatives from the point stencil. */
    double t1[kMaxCV], t2[kMaxCV], du[kMaxCV], dv[kMaxCV];
    s.EvaluateStencil(uv, w);
    /* two directions into the triangle from the corner, and how to combine
     * them into d/da and d/db: corner 0: e1=(1,0), e2=(0,1); corner 1:
     * e1=(-1,0), e2=(-1,1) -> d/da = -D1, d/db = D2 - D1; corner 2:
     * e1=(0,-1), e2=(1,-1) -> d/db = -D1, d/da = D2 - D1. */
    static const double dirs[3][2][2] = {{{1, 0}, {0, 1}}, {{-1, 0}, {-1, 1}}, {{0, -1}, {1, -1}}};
    /* the Gregory patch's rational terms vary fast near the triangle's
     * border: scale the step with the distance to it */
    double border = std::fmin(std::fmin(a, b), 1 - a - b);
    double h = std::fmin(kFdStepMax, std::fmax(border / 16, kFdStepMin));
    fd_dir(s, n, a, b, dirs[region][0], h, du, t1, t2);
    fd_dir(s, n, a, b, dirs[region][1], h, dv, t1, t2);
    for (int i = 0; i < n; i++) {
        double da, db;
        if (region == 0) {
            da = du[i];
            db = dv[i];
        } else if (region == 1) {
            da = -du[i];
            db = dv[i] - du[i];
        } else {
            db = -du[i];
            da = dv[i] - du[i];
        }
        if (wa) wa[i] = da;
        if (wb) wb[i] = db;
    }
    return n;
}

int hs__limit_stencil2(const hs__limit *lim, int face, double a, double b, int32_t *idx, double *w,
                       double *wa, double *wb, double *waa, double *wab, double *wbb) {
    const Bfr::Surface<double> &s = lim->surf[(size_t)face];
    int n;
    const int32_t *cv = hs__limit_face_points(lim, face, &n);
    std::memcpy(idx, cv, (size_t)n * sizeof *idx);
    const double uv[2] = {a, b};
    s.EvaluateStencil(uv, w, wa, wb, waa, wab, wbb);
    if (fd_region(lim, face, a, b) >= 0) hs__limit_stencil(lim, face, a, b, idx, w, wa, wb);
    return n;
}

} // extern "C"
