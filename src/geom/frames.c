/* src/geom/frames.c — face areas/normals, vertex normals, tangent frames (docs/design.md §2.2–2.3).
 *
 * c_f = (x1 - x0) x (x2 - x0); A_f = |c_f|/2; n_f = c_f/(|c_f| + 1e-6); n_v = normalised sum of the
 * unit normals c_f/|c_f|; frame rows bX, bY = n x bX, n.  Shape legend: V nv x 3, F nf x 3.
 */
#include "geom/frames.h"
#include "mesh/mesh.h"
#include "core/vec3.h"

#include <math.h>
#include <string.h>

int pn_face_is_degenerate(const pn_mesh *m, int f) {
    double c[3], e2;
    pn_face_cross(m, f, c, &e2);
    return !(pn_vec3_norm(c) > 1e-12 * e2);
}

void pn_face_areas(const pn_mesh *m, double *area) {
    for (int f = 0; f < m->nf; f++) {
        double c[3], e2;
        pn_face_cross(m, f, c, &e2);
        double n = pn_vec3_norm(c);
        area[f] = n > 1e-12 * e2 ? 0.5 * n : 0.0;
    }
}

void pn_face_normals(const pn_mesh *m, double *N) {
    for (int f = 0; f < m->nf; f++) {
        double c[3];
        pn_face_cross(m, f, c, NULL);
        double s = 1.0 / (pn_vec3_norm(c) + 1e-6);
        for (int d = 0; d < 3; d++) N[3 * f + d] = c[d] * s;
    }
}

void pn_vertex_normals(const pn_mesh *m, double *N) {
    memset(N, 0, (size_t)m->nv * 3 * sizeof *N);
    for (int f = 0; f < m->nf; f++) {
        double c[3];
        pn_face_cross(m, f, c, NULL);
        double n = pn_vec3_norm(c);
        if (!(n > 0)) continue; /* zero cross product: no direction to add */
        for (int k = 0; k < 3; k++)
            for (int d = 0; d < 3; d++) N[3 * (size_t)m->F[3 * f + k] + d] += c[d] / n;
    }
    for (int v = 0; v < m->nv; v++) {
        double *n = N + 3 * (size_t)v;
        double l = pn_vec3_norm(n);
        if (!(l > 1e-10)) { /* isolated vertex or cancelling fan: deterministic fallback */
            n[0] = 0;
            n[1] = 0;
            n[2] = 1;
            continue;
        }
        for (int d = 0; d < 3; d++) n[d] /= l;
    }
}

void pn_vertex_frames(const double *normals, int nv, double *frames) {
    for (int v = 0; v < nv; v++) {
        const double *n = normals + 3 * (size_t)v;
        double *fr = frames + 9 * (size_t)v;
        double a[3] = {1, 0, 0};
        if (!(fabs(n[0]) < 0.9)) {
            a[0] = 0;
            a[1] = 1;
        }
        double dot = a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
        double bx[3] = {a[0] - dot * n[0], a[1] - dot * n[1], a[2] - dot * n[2]};
        double s = 1.0 / (pn_vec3_norm(bx) + 1e-6);
        for (int d = 0; d < 3; d++) bx[d] *= s;
        fr[0] = bx[0];
        fr[1] = bx[1];
        fr[2] = bx[2];
        pn_vec3_cross(n, bx, fr + 3); /* bY = n x bX */
        fr[6] = n[0];
        fr[7] = n[1];
        fr[8] = n[2];
    }
}
