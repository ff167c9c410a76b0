/* src/edit/transplant.c — the partial edit of a pose of the same mesh, from its own Jacobians
 * (edit/transplant.h). */
#include "edit/transplant.h"
#include "edit/edit.h"
#include "geom/face_grad.h"
#include "geom/poisson.h"

#include <math.h>
#include <string.h>

static pn_status check_registered(const pn_mesh *X, const pn_mesh *Y) {
    if (Y->nv != X->nv || Y->nf != X->nf)
        return PN_FAIL(PN_ERR_INVALID, "transplant: the target has %d vertices and %d faces, the "
                       "source %d and %d (a transplant needs a pose of the source mesh itself)",
                       Y->nv, Y->nf, X->nv, X->nf);
    for (int t = 0; t < X->nf; t++)
        if (memcmp(X->F + 3L * t, Y->F + 3L * t, 3 * sizeof *X->F))
            return PN_FAIL(PN_ERR_INVALID, "transplant: face %d of the target is (%d %d %d), of "
                           "the source (%d %d %d) (a transplant needs a pose of the source mesh "
                           "itself)", t, (int)Y->F[3L * t], (int)Y->F[3L * t + 1],
                           (int)Y->F[3L * t + 2], (int)X->F[3L * t], (int)X->F[3L * t + 1],
                           (int)X->F[3L * t + 2]);
    for (long i = 0; i < 3L * Y->nv; i++)
        if (!isfinite(Y->V[i]))
            return PN_FAIL(PN_ERR_INVALID, "transplant: vertex %ld of the target is not finite",
                           i / 3);
    return PN_OK;
}

pn_status pn_edit_transplant(const pn_mesh *X, const pn_operators *op, const pn_mesh *Y,
                             const double *m, double alpha, pn_edit_frame frame, double *V) {
    pn_status s;
    const pn_poisson *P = &op->poisson;
    if (!P->comp || op->nv != X->nv || op->nf != X->nf)
        return PN_FAIL(PN_ERR_INVALID, "transplant: the operators are not the source's or have no "
                       "Poisson system");
    if ((s = check_registered(X, Y)) != PN_OK) return s;
    if (!isfinite(alpha)) return PN_FAIL(PN_ERR_INVALID, "transplant: alpha is not finite");
    const int nf = X->nf, nv = X->nv;
    double *JX = pn_malloc_array((size_t)nf * 9, sizeof *JX);
    double *Jfull = pn_malloc_array((size_t)nf * 9, sizeof *Jfull);
    double *J = pn_malloc_array((size_t)nf * 9, sizeof *J);
    double *U = pn_malloc_array((size_t)nv * 3, sizeof *U);
    double *w = pn_malloc_array((size_t)nv, sizeof *w);
    double *acc = pn_malloc_array(8 * (size_t)P->ncomp, sizeof *acc);
    pn_frame_parts parts = {0};
    if (!JX || !Jfull || !J || !U || !w || !acc) { s = PN_ERR_NOMEM; goto done; }
    pn_face_jacobians(&P->G, X->V, JX);
    pn_face_jacobians(&P->G, Y->V, Jfull);
    for (long k = 0; k < 9L * nf; k++) Jfull[k] = JX[k] + alpha * (Jfull[k] - JX[k]);
    for (int t = 0; t < nf; t++) {
        const double a = m ? m[t] : 1.0;
        for (int k = 0; k < 9; k++) {
            const long i = 9L * t + k;
            J[i] = a == 0 ? JX[i] : a == 1 ? Jfull[i] : JX[i] + a * (Jfull[i] - JX[i]);
        }
    }
    if (m && frame == PN_EDIT_FRAME_PARENT) {
        if ((s = pn_frame_parts_build(X, m, NULL, &parts)) != PN_OK) goto done;
        if (parts.n > 0 && parts.band_at[parts.n] > 0 &&
            (s = pn_frame_apply_parent(&parts, m, Jfull, P->dblarea, J)) != PN_OK)
            goto done;
    }
    if ((s = pn_poisson_solve(P, J, U, 1)) != PN_OK) goto done;
    const int any = m ? pn_edit_anchor_weights(X, &m, 1, w) : 0;
    memcpy(V, U, (size_t)nv * 3 * sizeof *V);
    pn_poisson_anchor(P, X->V, any ? w : NULL, V, acc);
done:
    pn_frame_parts_free(&parts);
    pn_free(JX); pn_free(Jfull); pn_free(J); pn_free(U); pn_free(w); pn_free(acc);
    return s;
}
