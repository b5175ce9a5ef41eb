/*
 * test_limit_refine.cpp — the limit surface against OpenSubdiv's own uniform
 * Loop refinement: the control mesh is refined 6 times uniformly
 * (Far::TopologyRefiner::RefineUniform + PrimvarRefiner::Interpolate) and the
 * refined vertices are pushed to the limit (PrimvarRefiner::Limit). Each
 * refined vertex's (base face, a, b) is tracked through the refinement (a
 * face's 4 children take their corners from the parent's 3 vertex-children
 * and 3 edge-children), and hs_surface_evaluate there must give the same
 * point: to <= 1e-4 x bounding-box diagonal everywhere (Bfr approximates the
 * surface near extraordinary vertices by Gregory patches at its level 6),
 * and to round-off away from the irregular corners.
 */
#include "surface.h"
#include "test_util.h"

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

using namespace OpenSubdiv::OPENSUBDIV_VERSION;

namespace {

struct Mesh {
    std::vector<double> P;
    std::vector<int32_t> F;
    int nv() const { return (int)P.size() / 3; }
    int nf() const { return (int)F.size() / 3; }
};

struct Vtx {
    double p[3];
    void Clear(void * = nullptr) { p[0] = p[1] = p[2] = 0; }
    void AddWithWeight(const Vtx &v, float w) {
        p[0] += w * v.p[0]; p[1] += w * v.p[1]; p[2] += w * v.p[2];
    }
};

Mesh bipyramid(int n, bool open) {
    Mesh m;
    m.P = {0, 0, 1.3, 0, 0, -0.8};
    for (int i = 0; i < n; i++) {
        double t = 2 * M_PI * i / n;
        m.P.insert(m.P.end(), {std::cos(t), 1.2 * std::sin(t), 0.1 * std::sin(3 * t)});
    }
    for (int i = 0; i < n; i++) {
        int a = 2 + i, b = 2 + (i + 1) % n;
        m.F.insert(m.F.end(), {0, a, b});
        if (!open) m.F.insert(m.F.end(), {1, b, a});
    }
    if (open) { /* drop the unused bottom apex: renumber */
        m.P.erase(m.P.begin() + 3, m.P.begin() + 6);
        for (auto &v : m.F)
            if (v > 1) v--;
    }
    return m;
}

Mesh icosahedron(unsigned long long seed) {
    Mesh m;
    double t = (1.0 + std::sqrt(5.0)) / 2.0;
    m.P = {-1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t,
           0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1};
    m.F = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6,
           7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7,
           9, 8, 1};
    tu_rng rng = {seed};
    for (auto &x : m.P) x *= 1 + 0.1 * (tu_uniform(&rng) - 0.5);
    return m;
}

/* Planar hexagon of a regular grid with R rings, made wavy in z. */
Mesh hexpatch(int R) {
    Mesh m;
    int side = 2 * R + 1;
    std::vector<int> id((size_t)side * side, -1);
    for (int j = -R; j <= R; j++)
        for (int i = -R; i <= R; i++)
            if (std::abs(i + j) <= R) {
                id[(size_t)(j + R) * side + (i + R)] = m.nv();
                double x = i + 0.5 * j, y = j * std::sqrt(3.0) / 2;
                m.P.insert(m.P.end(), {x, y, 0.2 * std::sin(x) * std::cos(0.7 * y)});
            }
    auto at = [&](int i, int j) {
        return (std::abs(i) <= R && std::abs(j) <= R) ? id[(size_t)(j + R) * side + (i + R)] : -1;
    };
    for (int j = -R; j <= R; j++)
        for (int i = -R; i <= R; i++) {
            int p = at(i, j), q = at(i + 1, j), r = at(i, j + 1), s = at(i + 1, j + 1);
            if (p >= 0 && q >= 0 && r >= 0) m.F.insert(m.F.end(), {p, q, r});
            if (q >= 0 && s >= 0 && r >= 0) m.F.insert(m.F.end(), {q, s, r});
        }
    return m;
}

double diagonal(const Mesh &m) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int v = 0; v < m.nv(); v++)
        for (int c = 0; c < 3; c++) {
            lo[c] = std::min(lo[c], m.P[3 * v + c]);
            hi[c] = std::max(hi[c], m.P[3 * v + c]);
        }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

/* Compare; returns the worst error / diagonal, and (via *worst_regular) the
 * worst away from the Gregory corner regions of irregular faces. */
double compare_with_refinement(const Mesh &m, int levels, double *worst_regular) {
    hs_surface *s = nullptr;
    CHECK_OK(hs__surface_create_raw(m.nv(), m.nf(), m.F.data(), &s));
    if (!s) return 1e300;
    std::vector<int> vpf((size_t)m.nf(), 3);
    Far::TopologyDescriptor desc;
    desc.numVertices = m.nv();
    desc.numFaces = m.nf();
    desc.numVertsPerFace = vpf.data();
    desc.vertIndicesPerFace = m.F.data();
    Sdc::Options sdc;
    sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
    typedef Far::TopologyRefinerFactory<Far::TopologyDescriptor> Factory;
    std::unique_ptr<Far::TopologyRefiner> ref(
        Factory::Create(desc, Factory::Options(Sdc::SCHEME_LOOP, sdc)));
    CHECK(ref != nullptr);
    if (!ref) { hs_surface_destroy(s); return 1e300; }
    Far::TopologyRefiner::UniformOptions uo(levels);
    uo.fullTopologyInLastLevel = true;
    ref->RefineUniform(uo);

    /* positions through the levels; float weights are OpenSubdiv's, the data is double */
    std::vector<std::vector<Vtx>> pos((size_t)levels + 1);
    pos[0].resize((size_t)m.nv());
    for (int v = 0; v < m.nv(); v++)
        for (int c = 0; c < 3; c++) pos[0][(size_t)v].p[c] = m.P[3 * (size_t)v + c];
    Far::PrimvarRefiner pr(*ref);
    for (int l = 1; l <= levels; l++) {
        pos[(size_t)l].resize((size_t)ref->GetLevel(l).GetNumVertices());
        pr.Interpolate(l, pos[(size_t)l - 1], pos[(size_t)l]);
    }
    std::vector<Vtx> lim(pos[(size_t)levels].size());
    pr.Limit(pos[(size_t)levels], lim);

    /* per face of each level: base face and the (a, b) of its 3 corners */
    struct FaceParam { int base; std::array<double, 6> ab; };
    std::vector<FaceParam> cur((size_t)m.nf());
    for (int f = 0; f < m.nf(); f++) cur[(size_t)f] = {f, {0, 0, 1, 0, 0, 1}};
    for (int l = 0; l < levels; l++) {
        const Far::TopologyLevel &L = ref->GetLevel(l);
        const Far::TopologyLevel &C = ref->GetLevel(l + 1);
        std::vector<FaceParam> next((size_t)C.GetNumFaces());
        for (int f = 0; f < L.GetNumFaces(); f++) {
            Far::ConstIndexArray fv = L.GetFaceVertices(f), fe = L.GetFaceEdges(f);
            int child[6];
            double cab[12];
            const FaceParam &fp = cur[(size_t)f];
            for (int k = 0; k < 3; k++) {
                child[k] = L.GetVertexChildVertex(fv[k]);
                cab[2 * k] = fp.ab[2 * k];
                cab[2 * k + 1] = fp.ab[2 * k + 1];
                /* face edge k joins corners k and k+1 */
                child[3 + k] = L.GetEdgeChildVertex(fe[k]);
                cab[2 * (3 + k)] = 0.5 * (fp.ab[2 * k] + fp.ab[2 * ((k + 1) % 3)]);
                cab[2 * (3 + k) + 1] = 0.5 * (fp.ab[2 * k + 1] + fp.ab[2 * ((k + 1) % 3) + 1]);
            }
            Far::ConstIndexArray cf = L.GetFaceChildFaces(f);
            for (int i = 0; i < cf.size(); i++) {
                Far::ConstIndexArray cv = C.GetFaceVertices(cf[i]);
                FaceParam np{fp.base, {}};
                for (int k = 0; k < 3; k++) {
                    int found = -1;
                    for (int j = 0; j < 6; j++)
                        if (child[j] == cv[k]) found = j;
                    CHECK(found >= 0);
                    if (found < 0) found = 0;
                    np.ab[2 * k] = cab[2 * found];
                    np.ab[2 * k + 1] = cab[2 * found + 1];
                }
                next[(size_t)cf[i]] = np;
            }
        }
        cur.swap(next);
    }

    const Far::TopologyLevel &L = ref->GetLevel(levels);
    std::vector<int32_t> faces;
    std::vector<double> ab;
    std::vector<int> vid;
    for (int f = 0; f < L.GetNumFaces(); f++) {
        Far::ConstIndexArray fv = L.GetFaceVertices(f);
        for (int k = 0; k < 3; k++) {
            faces.push_back(cur[(size_t)f].base);
            ab.push_back(cur[(size_t)f].ab[2 * k]);
            ab.push_back(cur[(size_t)f].ab[2 * k + 1]);
            vid.push_back(fv[k]);
        }
    }
    std::vector<double> out(3 * faces.size());
    CHECK_OK(hs_surface_evaluate(s, m.P.data(), m.P.size(), faces.size(), faces.data(), ab.data(),
                                 out.data(), nullptr, nullptr));
    double diag = diagonal(m), worst = 0, worst_reg = 0;
    const double g = 1.0 / 64;
    for (size_t i = 0; i < faces.size(); i++) {
        const double *q = lim[(size_t)vid[i]].p, *p = &out[3 * i];
        double e = std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                             (p[2] - q[2]) * (p[2] - q[2])) / diag;
        worst = std::max(worst, e);
        double a = ab[2 * i], b = ab[2 * i + 1];
        bool corner = !hs__limit_face_regular(s->lim, faces[i]) && (a + b < g * 1.01 || a > 1 - g * 1.01 || b > 1 - g * 1.01);
        if (!corner) worst_reg = std::max(worst_reg, e);
    }
    hs_surface_destroy(s);
    *worst_regular = worst_reg;
    return worst;
}

void run_mesh(const char *name, const Mesh &m) {
    double reg = 0;
    double worst = compare_with_refinement(m, 6, &reg);
    fprintf(stderr, "    %-28s worst |S - refined limit| = %.3g x diagonal (%.3g outside Gregory corners)\n",
            name, worst, reg);
    CHECKF(worst <= 1e-4, "%s: %g", name, worst); /* the requirement */
    CHECKF(worst <= 1e-6, "%s: %g (regression guard: measured ~2e-8)", name, worst);
    /* OpenSubdiv's refinement weights are floats: agreement to ~1e-6 */
    CHECKF(reg <= 1e-5, "%s: %g outside the Gregory corners", name, reg);
}

void test_refine_closed() {
    run_mesh("icosahedron (valence 5)", icosahedron(3));
    run_mesh("bipyramid 3 (valence 3, 4)", bipyramid(3, false));
    run_mesh("bipyramid 7 (valence 7, 4)", bipyramid(7, false));
}

void test_refine_open() {
    run_mesh("open fan 8 (boundary)", bipyramid(8, true));
    run_mesh("wavy hex patch (boundary)", hexpatch(3));
}

} // namespace

int main() {
    RUN(test_refine_closed);
    RUN(test_refine_open);
    return test_summary();
}
