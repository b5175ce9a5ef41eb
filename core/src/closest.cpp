/*
 * closest.cpp — a k-d tree over 3D points (nanoflann), behind the C
 * interface of closest.h. Every entry point catches every exception.
 */
#include "closest.h"

#include <nanoflann.hpp>

#include <cstring>
#include <memory>
#include <new>
#include <vector>

#ifndef HS__KDTREE_LEAF
#define HS__KDTREE_LEAF 16 /* points per leaf */
#endif

namespace {

struct Cloud {
    std::vector<double> pts; /* 3n */
    size_t kdtree_get_point_count() const { return pts.size() / 3; }
    double kdtree_get_pt(size_t i, size_t d) const { return pts[3 * i + d]; }
    template <class BBOX> bool kdtree_get_bbox(BBOX &) const { return false; }
};

typedef nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3,
                                            uint32_t>
    Tree;

} // namespace

struct hs__kdtree {
    Cloud cloud;
    std::unique_ptr<Tree> tree;
};

extern "C" {

hs_status hs__kdtree_create(const double *points, size_t n, hs__kdtree **out) {
    if (!points || !out || n == 0 || n >= 0xffffffffu)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__kdtree_create: %zu points (need 1 to 2^32-1)", n);
    try {
        std::unique_ptr<hs__kdtree> t(new hs__kdtree);
        t->cloud.pts.assign(points, points + 3 * n);
        t->tree.reset(new Tree(3, t->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(HS__KDTREE_LEAF)));
        *out = t.release();
        return HS_OK;
    } catch (const std::bad_alloc &) {
        return hs__error(HS_ERR_NO_MEMORY, "hs__kdtree_create: out of memory for %zu points", n);
    } catch (const std::exception &e) {
        return hs__error(HS_ERR_INTERNAL, "hs__kdtree_create: %s", e.what());
    } catch (...) {
        return hs__error(HS_ERR_INTERNAL, "hs__kdtree_create: unknown exception");
    }
}

void hs__kdtree_destroy(hs__kdtree *t) { delete t; }

size_t hs__kdtree_nearest(const hs__kdtree *t, const double q[3], double *dist2) {
    uint32_t idx = 0;
    double d2 = 0;
    try {
        nanoflann::KNNResultSet<double, uint32_t> rs(1);
        rs.init(&idx, &d2);
        t->tree->findNeighbors(rs, q, nanoflann::SearchParams(0, 0, false));
    } catch (...) {
        /* findNeighbors only throws on an unbuilt tree, which create rules out */
        idx = 0;
        const double *p = t->cloud.pts.data();
        d2 = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
    }
    if (dist2) *dist2 = d2;
    return idx;
}

} // extern "C"
