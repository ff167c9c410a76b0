/* src/core/vec3.h — the small 3-vector helpers every module shares (one copy, one argument order:
 * inputs first, the output last).  Vectors are double[3]; outputs may not alias inputs except
 * where said. */
#ifndef PN_CORE_VEC3_H
#define PN_CORE_VEC3_H

#include <math.h>

static inline double pn_vec3_dot(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline double pn_vec3_norm(const double *a) { return sqrt(pn_vec3_dot(a, a)); }

/* out = a - b (out may alias a or b). */
static inline void pn_vec3_sub(const double *a, const double *b, double *out) {
    out[0] = a[0] - b[0];
    out[1] = a[1] - b[1];
    out[2] = a[2] - b[2];
}

/* out = a x b (out must not alias a or b). */
static inline void pn_vec3_cross(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* out = (b - a) x (c - a): the triangle's normal times twice its area. */
static inline void pn_vec3_tri_cross(const double *a, const double *b, const double *c,
                                     double *out) {
    double u[3], w[3];
    pn_vec3_sub(b, a, u);
    pn_vec3_sub(c, a, w);
    pn_vec3_cross(u, w, out);
}

/* a /= |a| in place when |a| > 0 (a zero vector is left as it is); returns |a|. */
static inline double pn_vec3_normalize(double *a) {
    double n = pn_vec3_norm(a);
    if (n > 0) { a[0] /= n; a[1] /= n; a[2] /= n; }
    return n;
}

#endif
