/*
 * gltf_export.cpp — the glTF 2.0 adapter over tinygltf (see gltf_export.h).
 * Only assembly and serialization happen here; all maths is in export.c.
 *
 * Layout of the one buffer: a bufferView per accessor, each starting at a
 * multiple of 4 bytes. Vertex attributes (ARRAY_BUFFER) and indices
 * (ELEMENT_ARRAY_BUFFER) carry a target; inverse bind matrices and
 * animation data carry none (the validator requires that of IBMs). POSITION
 * accessors, morph-target POSITION accessors and animation inputs have
 * min/max, computed from the float values written.
 */
#include "gltf_export.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cfloat>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <sstream>
#include <string>
#include <vector>

namespace {

using tinygltf::Accessor;
using tinygltf::BufferView;

struct Builder {
    tinygltf::Model m;
    std::vector<unsigned char> &data() { return m.buffers[0].data; }

    int view(const void *src, size_t bytes, int target) {
        auto &d = data();
        while (d.size() % 4) d.push_back(0);
        BufferView bv;
        bv.buffer = 0;
        bv.byteOffset = d.size();
        bv.byteLength = bytes;
        if (target) bv.target = target;
        const unsigned char *p = static_cast<const unsigned char *>(src);
        d.insert(d.end(), p, p + bytes);
        m.bufferViews.push_back(bv);
        return int(m.bufferViews.size() - 1);
    }

    /* A float accessor of `count` elements of `comps` components. */
    int floats(const float *v, size_t count, int comps, int type, int target, bool minmax) {
        Accessor a;
        a.bufferView = view(v, count * comps * sizeof(float), target);
        a.byteOffset = 0;
        a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        a.count = count;
        a.type = type;
        if (minmax && count) {
            a.minValues.assign(comps, DBL_MAX);
            a.maxValues.assign(comps, -DBL_MAX);
            for (size_t i = 0; i < count; i++)
                for (int c = 0; c < comps; c++) {
                    double x = v[i * comps + c];
                    a.minValues[c] = std::min(a.minValues[c], x);
                    a.maxValues[c] = std::max(a.maxValues[c], x);
                }
        }
        m.accessors.push_back(a);
        return int(m.accessors.size() - 1);
    }
};

tinygltf::Value string_array(const char *const *names, int n) {
    tinygltf::Value::Array arr;
    for (int i = 0; i < n; i++) arr.push_back(tinygltf::Value(std::string(names[i] ? names[i] : "")));
    return tinygltf::Value(arr);
}

hs_status encode(const hs__gltf_scene *s, int binary, void **bytes, size_t *size) {
    Builder b;
    tinygltf::Model &m = b.m;
    m.asset.version = "2.0";
    m.asset.generator = s->generator ? s->generator : "handshape";
    m.buffers.resize(1);
    b.data().reserve(size_t(s->nv) * (32 + 12 * size_t(s->num_targets)) + size_t(s->nf) * 12 + 65536);

    /* material */
    tinygltf::Material mat;
    mat.name = s->material_name ? s->material_name : "skin";
    mat.pbrMetallicRoughness.baseColorFactor = {s->base_color[0], s->base_color[1], s->base_color[2],
                                                s->base_color[3]};
    mat.pbrMetallicRoughness.metallicFactor = s->metallic;
    mat.pbrMetallicRoughness.roughnessFactor = s->roughness;
    m.materials.push_back(mat);

    /* mesh */
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = 0;
    prim.attributes["POSITION"] =
        b.floats(s->positions, size_t(s->nv), 3, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    prim.attributes["NORMAL"] =
        b.floats(s->normals, size_t(s->nv), 3, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    {
        Accessor a;
        a.bufferView = b.view(s->joints, size_t(s->nv) * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
        a.count = size_t(s->nv);
        a.type = TINYGLTF_TYPE_VEC4;
        m.accessors.push_back(a);
        prim.attributes["JOINTS_0"] = int(m.accessors.size() - 1);
    }
    prim.attributes["WEIGHTS_0"] =
        b.floats(s->weights, size_t(s->nv), 4, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    {
        Accessor a;
        size_t n = size_t(s->nf) * 3;
        if (s->nv <= 65535) {
            std::vector<uint16_t> idx(n);
            for (size_t i = 0; i < n; i++) idx[i] = uint16_t(s->indices[i]);
            a.bufferView = b.view(idx.data(), n * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
            a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
        } else {
            a.bufferView = b.view(s->indices, n * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
            a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        }
        a.count = n;
        a.type = TINYGLTF_TYPE_SCALAR;
        m.accessors.push_back(a);
        prim.indices = int(m.accessors.size() - 1);
    }
    for (int t = 0; t < s->num_targets; t++) {
        std::map<std::string, int> target;
        target["POSITION"] = b.floats(s->target_positions + size_t(t) * 3 * size_t(s->nv), size_t(s->nv), 3,
                                      TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
        prim.targets.push_back(target);
    }
    tinygltf::Mesh mesh;
    mesh.name = s->mesh_name ? s->mesh_name : "hand";
    mesh.primitives.push_back(prim);
    if (s->num_targets > 0) {
        mesh.weights.assign(size_t(s->num_targets), 0.0);
        tinygltf::Value::Object ex;
        ex["targetNames"] = string_array(s->target_names, s->num_targets);
        mesh.extras = tinygltf::Value(ex);
    }
    m.meshes.push_back(mesh);

    /* nodes: 0 = the skinned mesh (a scene root without transform), 1.. = joints */
    tinygltf::Node mesh_node;
    mesh_node.name = mesh.name;
    mesh_node.mesh = 0;
    mesh_node.skin = 0;
    m.nodes.push_back(mesh_node);
    const int j0 = 1;
    for (int j = 0; j < s->num_joints; j++) {
        tinygltf::Node n;
        n.name = s->joint_names[j];
        n.translation.assign(s->joint_translation + 3 * j, s->joint_translation + 3 * j + 3);
        n.rotation.assign(s->joint_rotation + 4 * j, s->joint_rotation + 4 * j + 4);
        m.nodes.push_back(n);
    }
    int root = -1;
    for (int j = 0; j < s->num_joints; j++) {
        int p = s->joint_parent[j];
        if (p < 0) { if (root < 0) root = j; continue; }
        m.nodes[size_t(j0 + p)].children.push_back(j0 + j);
    }

    /* skin */
    tinygltf::Skin skin;
    skin.name = "hand-skin";
    for (int j = 0; j < s->num_joints; j++) skin.joints.push_back(j0 + j);
    skin.skeleton = root >= 0 ? j0 + root : -1;
    skin.inverseBindMatrices =
        b.floats(s->inverse_bind, size_t(s->num_joints), 16, TINYGLTF_TYPE_MAT4, 0, false);
    m.skins.push_back(skin);

    /* preview animation */
    if (s->num_keys > 0 && s->num_channels > 0) {
        tinygltf::Animation an;
        an.name = s->animation_name ? s->animation_name : "preview";
        int input = b.floats(s->anim_times, size_t(s->num_keys), 1, TINYGLTF_TYPE_SCALAR, 0, true);
        for (int c = 0; c < s->num_channels; c++) {
            tinygltf::AnimationSampler smp;
            smp.input = input;
            smp.output = b.floats(s->anim_rotations + size_t(c) * size_t(s->num_keys) * 4, size_t(s->num_keys), 4,
                                  TINYGLTF_TYPE_VEC4, 0, false);
            smp.interpolation = "LINEAR";
            an.samplers.push_back(smp);
            tinygltf::AnimationChannel ch;
            ch.sampler = c;
            ch.target_node = j0 + s->anim_joint[c];
            ch.target_path = "rotation";
            an.channels.push_back(ch);
        }
        m.animations.push_back(an);
    }

    tinygltf::Scene scene;
    scene.name = "handshape";
    scene.nodes.push_back(0);
    if (root >= 0) scene.nodes.push_back(j0 + root);
    m.scenes.push_back(scene);
    m.defaultScene = 0;

    auto &d = b.data();
    while (d.size() % 4) d.push_back(0);

    if (s->extras_json && s->extras_json[0]) {
        /* a provenance text (frame, level, K) as asset.extras.handshape */
        tinygltf::Value::Object ex;
        ex["handshape"] = tinygltf::Value(std::string(s->extras_json));
        m.asset.extras = tinygltf::Value(ex);
    }

    tinygltf::TinyGLTF io;
    std::ostringstream os;
    if (!io.WriteGltfSceneToStream(&m, os, !binary, binary != 0))
        return hs__error(HS_ERR_INTERNAL, "hs__gltf_encode: tinygltf could not serialize the document");
    std::string str = os.str();
    void *out = std::malloc(str.size() ? str.size() : 1);
    if (!out) return hs__error(HS_ERR_NO_MEMORY, "hs__gltf_encode: out of memory (%zu bytes)", str.size());
    std::memcpy(out, str.data(), str.size());
    *bytes = out;
    *size = str.size();
    return HS_OK;
}

/* Accessor data as doubles (float, or normalized/unnormalized integers). */
bool read_accessor(const tinygltf::Model &m, int index, std::vector<double> &out, int &comps) {
    if (index < 0 || size_t(index) >= m.accessors.size()) return false;
    const Accessor &a = m.accessors[size_t(index)];
    if (a.bufferView < 0 || size_t(a.bufferView) >= m.bufferViews.size()) return false;
    const BufferView &bv = m.bufferViews[size_t(a.bufferView)];
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size()) return false;
    const auto &data = m.buffers[size_t(bv.buffer)].data;
    comps = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (comps <= 0 || csize <= 0) return false;
    size_t stride = bv.byteStride ? bv.byteStride : size_t(comps * csize);
    size_t start = bv.byteOffset + a.byteOffset;
    if (a.count && start + (a.count - 1) * stride + size_t(comps * csize) > data.size()) return false;
    out.resize(a.count * size_t(comps));
    for (size_t i = 0; i < a.count; i++)
        for (int c = 0; c < comps; c++) {
            const unsigned char *p = data.data() + start + i * stride + size_t(c * csize);
            double v = 0;
            switch (a.componentType) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); v = f; break; }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = *p; break;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t u; std::memcpy(&u, p, 2); v = u; break; }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t u; std::memcpy(&u, p, 4); v = u; break; }
            default: return false;
            }
            out[i * size_t(comps) + size_t(c)] = v;
        }
    return true;
}

hs_status read_summary(const char *path, hs__gltf_summary *s) {
    const char *fn = "hs__gltf_read_summary";
    tinygltf::TinyGLTF io;
    tinygltf::Model m;
    std::string err, warn, p(path);
    bool glb = p.size() >= 4 && (p.compare(p.size() - 4, 4, ".glb") == 0 || p.compare(p.size() - 4, 4, ".GLB") == 0);
    bool ok = glb ? io.LoadBinaryFromFile(&m, &err, &warn, p) : io.LoadASCIIFromFile(&m, &err, &warn, p);
    if (!ok) return hs__error(HS_ERR_FORMAT, "%s: '%s': %s", fn, path, err.c_str());
    std::memset(s, 0, sizeof *s);
    s->num_nodes = int(m.nodes.size());
    s->num_meshes = int(m.meshes.size());
    s->num_skins = int(m.skins.size());
    s->num_animations = int(m.animations.size());
    for (auto &a : m.animations) s->num_channels += int(a.channels.size());
    s->skeleton_root = -1;
    s->mesh_node_parent = -1;
    std::vector<int> parent(m.nodes.size(), -1);
    for (size_t i = 0; i < m.nodes.size(); i++)
        for (int c : m.nodes[i].children)
            if (c >= 0 && size_t(c) < m.nodes.size()) parent[size_t(c)] = int(i);
    for (size_t i = 0; i < m.nodes.size(); i++)
        if (m.nodes[i].mesh >= 0) { s->mesh_node_parent = parent[i]; break; }
    if (!m.skins.empty()) {
        const auto &sk = m.skins[0];
        s->num_joints = int(std::min<size_t>(sk.joints.size(), 64));
        for (int j = 0; j < s->num_joints; j++) {
            int n = sk.joints[size_t(j)];
            if (n < 0 || size_t(n) >= m.nodes.size()) return hs__error(HS_ERR_FORMAT, "%s: bad joint node", fn);
            const auto &node = m.nodes[size_t(n)];
            std::snprintf(s->joint_names[j], sizeof s->joint_names[j], "%s", node.name.c_str());
            s->joint_parent[j] = -1;
            for (int k = 0; k < s->num_joints; k++)
                if (sk.joints[size_t(k)] == parent[size_t(n)]) s->joint_parent[j] = k;
            if (sk.skeleton == n) s->skeleton_root = j;
            for (int c = 0; c < 3; c++) s->joint_translation[3 * j + c] = node.translation.size() == 3 ? node.translation[size_t(c)] : 0;
            for (int c = 0; c < 4; c++) s->joint_rotation[4 * j + c] = node.rotation.size() == 4 ? node.rotation[size_t(c)] : (c == 3 ? 1 : 0);
        }
        std::vector<double> ibm;
        int comps = 0;
        if (read_accessor(m, sk.inverseBindMatrices, ibm, comps) && comps == 16)
            for (size_t i = 0; i < ibm.size() && i < 64 * 16; i++) s->inverse_bind[i] = ibm[i];
    }
    if (!m.materials.empty()) {
        const auto &pbr = m.materials[0].pbrMetallicRoughness;
        for (int c = 0; c < 4 && size_t(c) < pbr.baseColorFactor.size(); c++) s->base_color[c] = pbr.baseColorFactor[size_t(c)];
        s->metallic = pbr.metallicFactor;
        s->roughness = pbr.roughnessFactor;
    }
    if (!m.meshes.empty() && !m.meshes[0].primitives.empty()) {
        const auto &mesh = m.meshes[0];
        const auto &pr = mesh.primitives[0];
        std::vector<double> v;
        int comps = 0;
        auto it = pr.attributes.find("POSITION");
        if (it != pr.attributes.end() && read_accessor(m, it->second, v, comps) && comps == 3) {
            s->num_vertices = int(v.size() / 3);
            s->positions = static_cast<double *>(std::malloc(v.size() * sizeof(double) + 8));
            if (!s->positions) return hs__error(HS_ERR_NO_MEMORY, "%s: out of memory", fn);
            std::memcpy(s->positions, v.data(), v.size() * sizeof(double));
        }
        s->has_normals = pr.attributes.count("NORMAL") ? 1 : 0;
        auto ij = pr.attributes.find("JOINTS_0"), iw = pr.attributes.find("WEIGHTS_0");
        std::vector<double> J, W;
        int cj = 0, cw = 0;
        if (ij != pr.attributes.end() && iw != pr.attributes.end() && read_accessor(m, ij->second, J, cj) &&
            read_accessor(m, iw->second, W, cw) && cj == 4 && cw == 4 && J.size() == W.size() &&
            J.size() == size_t(s->num_vertices) * 4) {
            s->has_skin_attributes = 1;
            s->joints_weights = static_cast<float *>(std::malloc(J.size() * 2 * sizeof(float) + 8));
            if (!s->joints_weights) return hs__error(HS_ERR_NO_MEMORY, "%s: out of memory", fn);
            for (size_t i = 0; i < size_t(s->num_vertices); i++)
                for (int c = 0; c < 4; c++) {
                    s->joints_weights[8 * i + size_t(c)] = float(J[4 * i + size_t(c)]);
                    s->joints_weights[8 * i + 4 + size_t(c)] = float(W[4 * i + size_t(c)]);
                }
        }
        if (pr.indices >= 0 && size_t(pr.indices) < m.accessors.size()) s->num_indices = int(m.accessors[size_t(pr.indices)].count);
        s->num_targets = int(pr.targets.size());
        if (mesh.extras.IsObject() && mesh.extras.Has("targetNames")) {
            const auto &names = mesh.extras.Get("targetNames");
            if (names.IsArray())
                for (size_t i = 0; i < names.ArrayLen() && i < 128; i++)
                    if (names.Get(int(i)).IsString())
                        std::snprintf(s->target_names[i], sizeof s->target_names[i], "%s", names.Get(int(i)).Get<std::string>().c_str());
        }
    }
    return HS_OK;
}

} // namespace

extern "C" hs_status hs__gltf_encode(const hs__gltf_scene *scene, int binary, void **bytes, size_t *size) {
    if (!scene || !bytes || !size) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__gltf_encode: NULL argument");
    try {
        return encode(scene, binary, bytes, size);
    } catch (const std::bad_alloc &) {
        return hs__error(HS_ERR_NO_MEMORY, "hs__gltf_encode: out of memory");
    } catch (const std::exception &e) {
        return hs__error(HS_ERR_INTERNAL, "hs__gltf_encode: %s", e.what());
    } catch (...) {
        return hs__error(HS_ERR_INTERNAL, "hs__gltf_encode: unknown exception");
    }
}

extern "C" hs_status hs__gltf_read_summary(const char *path, hs__gltf_summary *out) {
    if (!path || !out) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__gltf_read_summary: NULL argument");
    std::memset(out, 0, sizeof *out);
    try {
        hs_status st = read_summary(path, out);
        if (st != HS_OK) hs__gltf_summary_free(out);
        return st;
    } catch (const std::bad_alloc &) {
        hs__gltf_summary_free(out);
        return hs__error(HS_ERR_NO_MEMORY, "hs__gltf_read_summary: out of memory");
    } catch (const std::exception &e) {
        hs__gltf_summary_free(out);
        return hs__error(HS_ERR_FORMAT, "hs__gltf_read_summary: '%s': %s", path, e.what());
    } catch (...) {
        hs__gltf_summary_free(out);
        return hs__error(HS_ERR_INTERNAL, "hs__gltf_read_summary: unknown exception");
    }
}

extern "C" void hs__gltf_summary_free(hs__gltf_summary *s) {
    if (!s) return;
    std::free(s->positions);
    std::free(s->joints_weights);
    s->positions = nullptr;
    s->joints_weights = nullptr;
}
