/*
 * pose_preset.c — named hand poses (rest, fist, point, spread) as joint
 * angles of a model's DOFs: one table for the CLI's `template --pose`, the
 * exported hands' preview animation and any client of hs_model_pose_preset.
 *
 * Angles are by DOF name, so they follow the model's DOF table rather than a
 * fixed layout. The fist's thumb was chosen by rendering the posed template:
 * its metacarpal turned towards the palm (flex with twist) and its two
 * phalanges bent, so that it crosses the index and middle fingers' middle
 * phalanges as a closed fist holds it. With flex alone (the old preview's
 * 45 degrees on every thumb DOF and 30 of abduction) it pushed its tip into
 * the palm under the fingers.
 */
#include "handshape.h"
#include "internal.h"
#include "model.h"

#include <string.h>

typedef struct preset {
    const char *name;
    double mcp, pip, dip;  /* finger flexion at the three joints, degrees */
    double spread;         /* proximal abduction of the index (the others fan out from the middle) */
    double cup_ring, cup_pinky; /* the palm's cupping: ring and pinky metacarpal flexion */
    int index_straight;    /* the pointing finger stays straight */
    double thumb_cmc_flex, thumb_cmc_abduct, thumb_cmc_twist, thumb_mcp, thumb_ip;
} preset;

static const preset presets[] = {
    {"rest", 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
    {"fist", 85, 100, 60, 0, 10, 10, 0, 45, 5, 25, 50, 35},
    {"point", 85, 100, 60, 0, 10, 10, 1, 45, 5, 25, 50, 35},
    {"spread", -5, 0, 0, 15, 0, 0, 0, -10, 30, 0, -10, -10},
};
#define NUM_PRESETS ((int)(sizeof presets / sizeof presets[0]))

const char *hs_pose_preset_name(int i) { return i >= 0 && i < NUM_PRESETS ? presets[i].name : NULL; }

/* The preset's angle for one joint DOF, degrees. */
static double preset_angle(const preset *p, const char *dn) {
    if (!strncmp(dn, "thumb-", 6)) {
        if (!strcmp(dn, "thumb-metacarpal.flex")) return p->thumb_cmc_flex;
        if (!strcmp(dn, "thumb-metacarpal.abduct")) return p->thumb_cmc_abduct;
        if (!strcmp(dn, "thumb-metacarpal.twist")) return p->thumb_cmc_twist;
        if (!strcmp(dn, "thumb-phalanx-proximal.flex")) return p->thumb_mcp;
        if (!strcmp(dn, "thumb-phalanx-distal.flex")) return p->thumb_ip;
        return 0;
    }
    int index = !strncmp(dn, "index-", 6), middle = !strncmp(dn, "middle-", 7),
        ring = !strncmp(dn, "ring-", 5), pinky = !strncmp(dn, "pinky-", 6);
    if (index && p->index_straight) return 0;
    if (strstr(dn, "phalanx-proximal.flex")) return p->mcp;
    if (strstr(dn, "phalanx-intermediate.flex")) return p->pip;
    if (strstr(dn, "phalanx-distal.flex")) return p->dip;
    if (strstr(dn, "phalanx-proximal.abduct")) /* fanned about the middle finger */
        return index ? p->spread : middle ? 0 : ring ? -p->spread : pinky ? -2 * p->spread : 0;
    if (strstr(dn, "metacarpal.flex")) return ring ? p->cup_ring : pinky ? p->cup_pinky : 0;
    return 0;
}

int hs__pose_preset(const hs_model *m, const char *name, double *theta) {
    const preset *p = NULL;
    for (int i = 0; i < NUM_PRESETS; i++)
        if (!strcmp(presets[i].name, name)) p = &presets[i];
    if (!p) return 0;
    const double deg = 3.14159265358979323846 / 180;
    for (int d = 0; d < m->ndof; d++) {
        const hs__dof *q = &m->dofs[d];
        double v = q->kind == HS__DOF_JOINT ? preset_angle(p, q->name) * deg : 0;
        theta[d] = v < q->lower ? q->lower : v > q->upper ? q->upper : v;
    }
    return 1;
}

hs_status hs_model_pose_preset(const hs_model *m, const char *name, double *theta, size_t theta_count) {
    const char *fn = "hs_model_pose_preset";
    HS_TRY(hs__model_check(m, fn));
    HS_TRY(hs__check_ptr(name, fn, "name"));
    HS_TRY(hs__check_ptr(theta, fn, "theta"));
    if (theta_count != (size_t)m->ndof)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: theta has %zu values, the model has %d pose DOFs", fn,
                         theta_count, m->ndof);
    if (!hs__pose_preset(m, name, theta)) {
        char known[128] = "";
        for (int i = 0; i < NUM_PRESETS; i++) {
            if (i) strcat(known, ", ");
            strcat(known, presets[i].name);
        }
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: unknown pose '%.64s' (known: %s)", fn, name, known);
    }
    hs__clear_error();
    return HS_OK;
}
