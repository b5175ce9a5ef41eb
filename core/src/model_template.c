/*
 * model_template.c — the bare template as a model: K = 1, V_1 = the template
 * mesh, L_1 = its joints, the template's skinning and the default DOF table.
 */
#include "model.h"
#include "skeleton.h"
#include "template_hand.h"

hs_status hs_model_create_template(hs_model **out) {
    const char *fn = "hs_model_create_template";
    HS_TRY(hs__check_ptr(out, fn, "out"));
    hs__template_data t = {0};
    hs_status st = hs__template_build(&t);
    if (st == HS_OK) {
        hs__model_parts p = {.nv = t.nv, .nf = t.nf, .K = 1, .ndof = hs__dof_table_size(), .faces = t.faces,
                             .basis_v = t.verts, .basis_l = t.joints, .skin_j = t.skin_joint,
                             .skin_w = t.skin_weight, .dofs = hs__dof_table_get()};
        st = hs__model_create(&p, out);
    }
    hs__template_free(&t);
    if (st == HS_OK) hs__clear_error();
    return st;
}
