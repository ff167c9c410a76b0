/* src/synth/skin.c — compactly supported distance weights, dominant-bone labels, LBS.
 *
 * w_b ∝ φ((d_b - d*) / δ), φ(x) = (1 - x²)² for x < 1 (see skin.h); v' = Σ_b w_b (A_b v + t_b).
 * Shape legend: nv, nf, nb; W nv×nb; A nb×9; t nb×3.
 */
#include "synth/skin.h"
#include "synth/field.h"

#include <math.h>
#include <string.h>

static int is_ancestor(const pn_synth_skeleton *sk, int a, int b) { /* a is b or above it */
    for (; b >= 0; b = sk->bones[b].parent)
        if (b == a) return 1;
    return 0;
}

static int lca(const pn_synth_skeleton *sk, int a, int b) {
    for (; a >= 0; a = sk->bones[a].parent)
        if (is_ancestor(sk, a, b)) return a;
    return 0;
}

/* The nearest bone at p, or, where a bone on another branch of the tree comes within tau of the
 * nearest distance, the lowest common ancestor of those bones (the palm between two fingers,
 * the pelvis between the legs).  Outside these strips every bone on another branch is at least
 * tau >= delta farther than the nearest, so it has zero skinning weight there. */
static int bone_class(const pn_synth_identity *id, const double *p, double tau) {
    double db[PN_SYNTH_MAX_BONES];
    int best = pn_synth_bone_distances(id, p, db), cur = best;
    for (int b = 0; b < id->nb; b++)
        if (db[b] - db[best] < tau && !is_ancestor(id->skel, cur, b) &&
            !is_ancestor(id->skel, b, cur))
            cur = lca(id->skel, cur, b);
    return cur;
}

void pn_synth_skin_free(pn_synth_skin *s) {
    if (!s) return;
    pn_free(s->W);
    pn_free(s->bone);
    pn_free(s->label);
    memset(s, 0, sizeof *s);
}

pn_status pn_synth_skin_init(pn_synth_skin *s, const pn_mesh *rest, const pn_synth_identity *id) {
    memset(s, 0, sizeof *s);
    int nv = rest->nv, nf = rest->nf, nb = id->nb;
    s->W = pn_calloc((size_t)nv * nb, sizeof(double));
    s->bone = pn_malloc_array((size_t)nf, sizeof(int32_t));
    s->label = pn_malloc_array((size_t)nf, sizeof(int32_t));
    if (!s->W || !s->bone || !s->label) {
        pn_synth_skin_free(s);
        return PN_FAIL(PN_ERR_NOMEM, "synth: out of memory for skinning weights (%d vertices)", nv);
    }
    s->nv = nv;
    s->nf = nf;
    s->nb = nb;
    double delta = id->skel->skin_delta * id->scale, db[PN_SYNTH_MAX_BONES];
    for (int v = 0; v < nv; v++) {
        int best = pn_synth_bone_distances(id, &rest->V[3 * v], db);
        double *w = &s->W[(size_t)v * nb], sum = 0;
        for (int b = 0; b < nb; b++) {
            double x = (db[b] - db[best]) / delta;
            w[b] = x < 1 ? (1 - x * x) * (1 - x * x) : 0;
            sum += w[b];
        }
        for (int b = 0; b < nb; b++) w[b] /= sum; /* sum >= 1: the nearest bone has φ(0) = 1 */
    }
    int *vcls = pn_malloc_array((size_t)nv + 1, sizeof(int));
    if (!vcls) {
        pn_synth_skin_free(s);
        return PN_FAIL(PN_ERR_NOMEM, "synth: out of memory for labels (%d vertices)", nv);
    }
    for (int v = 0; v < nv; v++) vcls[v] = bone_class(id, &rest->V[3 * v], delta);
    for (int f = 0; f < nf; f++) {
        double c[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            for (int i = 0; i < 3; i++) c[i] += rest->V[3 * rest->F[3 * f + k] + i] / 3;
        int cls[4] = {bone_class(id, c, delta), vcls[rest->F[3 * f]], vcls[rest->F[3 * f + 1]],
                      vcls[rest->F[3 * f + 2]]};
        int b = cls[0], same = 1;
        for (int k = 1; k < 4; k++) same &= id->skel->bones[cls[k]].part == id->skel->bones[b].part;
        if (!same)
            for (int k = 1; k < 4; k++) b = lca(id->skel, b, cls[k]);
        s->bone[f] = b;
        s->label[f] = id->skel->bones[b].part;
    }
    pn_free(vcls);
    return PN_OK;
}

void pn_synth_skin_apply(double *Vout, const pn_synth_skin *s, const pn_mesh *rest,
                         const pn_synth_identity *id, const pn_synth_pose *p) {
    PN_ASSERT(s->nv == rest->nv && s->nb == id->nb && Vout != rest->V);
    double A[PN_SYNTH_MAX_BONES * 9], t[PN_SYNTH_MAX_BONES * 3];
    pn_synth_bone_transforms(A, t, id, p);
    for (int v = 0; v < s->nv; v++) {
        const double *x = &rest->V[3 * v], *w = &s->W[(size_t)v * s->nb];
        /* v' = v + Σ_b w_b ((A_b - I) v + t_b): equal to Σ_b w_b (A_b v + t_b) since Σ w_b = 1,
         * and exactly v where every weighted bone is at rest (A_b = I, t_b = 0 exactly). */
        double y[3] = {0, 0, 0};
        for (int b = 0; b < s->nb; b++) {
            if (w[b] == 0) continue;
            const double *Ab = &A[9 * b], *tb = &t[3 * b];
            for (int i = 0; i < 3; i++)
                y[i] += w[b] * ((Ab[3 * i] - (i == 0)) * x[0] + (Ab[3 * i + 1] - (i == 1)) * x[1] +
                                (Ab[3 * i + 2] - (i == 2)) * x[2] + tb[i]);
        }
        for (int i = 0; i < 3; i++) Vout[3 * v + i] = x[i] + y[i];
    }
}
