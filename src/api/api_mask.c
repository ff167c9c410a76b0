/* src/api/api_mask.c — face masks (include/pandas.h) over edit/mask.h. */
#include "api/api.h"
#include "edit/session.h"

#include <math.h>

static int rule_ok(pandas_mask_rule rule) {
    return rule == PANDAS_RULE_ANY || rule == PANDAS_RULE_ALL || rule == PANDAS_RULE_MAJORITY;
}

static pandas_status bad_rule(const char *fn, pandas_mask_rule rule) {
    return api_status(PN_FAIL(PN_ERR_INVALID, "%s: unknown vertex rule %d", fn, (int)rule));
}

pandas_status pandas_mask_read(const pandas_mesh *X, const char *path, int vertex,
                               pandas_mask_rule rule, double soft, double *m) {
    API_NEED(X, "pandas_mask_read");
    API_NEED(path, "pandas_mask_read");
    API_NEED(m, "pandas_mask_read");
    if (!rule_ok(rule)) return bad_rule("pandas_mask_read", rule);
    return api_status(pn_edit_mask_load(&X->m, path, vertex != 0, (pn_mask_rule)rule, soft, m));
}

pandas_status pandas_mask_from_faces(const pandas_mesh *X, int n, const int32_t *faces,
                                     double *m) {
    API_NEED(X, "pandas_mask_from_faces");
    API_NEED(m, "pandas_mask_from_faces");
    if (n > 0) API_NEED(faces, "pandas_mask_from_faces");
    for (int i = 0; i < n; i++)
        if (faces[i] < 0 || faces[i] >= X->m.nf)
            return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mask_from_faces: entry %d is face "
                                      "%d, outside [0, %d)", i, (int)faces[i], X->m.nf));
    for (int t = 0; t < X->m.nf; t++) m[t] = 0;
    for (int i = 0; i < n; i++) m[faces[i]] = 1;
    return PANDAS_OK;
}

pandas_status pandas_mask_from_vertices(const pandas_mesh *X, int n, const int32_t *vertices,
                                        pandas_mask_rule rule, double *m) {
    API_NEED(X, "pandas_mask_from_vertices");
    API_NEED(m, "pandas_mask_from_vertices");
    if (n > 0) API_NEED(vertices, "pandas_mask_from_vertices");
    if (!rule_ok(rule)) return bad_rule("pandas_mask_from_vertices", rule);
    for (int i = 0; i < n; i++)
        if (vertices[i] < 0 || vertices[i] >= X->m.nv)
            return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mask_from_vertices: entry %d is "
                                      "vertex %d, outside [0, %d)", i, (int)vertices[i], X->m.nv));
    double *vm = pn_calloc((size_t)X->m.nv, sizeof *vm);
    if (!vm) return PANDAS_ERR_NOMEM;
    for (int i = 0; i < n; i++) vm[vertices[i]] = 1;
    pn_mask_from_vertices(&X->m, vm, (pn_mask_rule)rule, m);
    pn_free(vm);
    return PANDAS_OK;
}

pandas_status pandas_mask_sphere(const pandas_mesh *X, const double center[3], double radius,
                                 pandas_mask_rule rule, double *m) {
    API_NEED(X, "pandas_mask_sphere");
    API_NEED(center, "pandas_mask_sphere");
    API_NEED(m, "pandas_mask_sphere");
    if (!rule_ok(rule)) return bad_rule("pandas_mask_sphere", rule);
    if (!isfinite(radius) || radius < 0)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mask_sphere: radius %g (must be finite "
                                  "and >= 0)", radius));
    return api_status(pn_mask_sphere(&X->m, center, radius, (pn_mask_rule)rule, m));
}

pandas_status pandas_mask_soften(const pandas_mesh *X, const double *m, double width, double *out) {
    API_NEED(X, "pandas_mask_soften");
    API_NEED(m, "pandas_mask_soften");
    API_NEED(out, "pandas_mask_soften");
    if (!(width > 0) || !isfinite(width))
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mask_soften: width %g (must be > 0)",
                                  width));
    pn_status s = pn_mask_check(m, X->m.nf, "pandas_mask_soften", 1);
    return api_status(s != PN_OK ? s : pn_mask_soften(&X->m, m, width, out));
}

int pandas_mask_count(const pandas_mesh *X, const double *m) {
    return X && m ? pn_mask_count(m, X->m.nf) : 0;
}

pandas_status pandas_mask_write(const pandas_mesh *X, const double *m, const char *path) {
    API_NEED(X, "pandas_mask_write");
    API_NEED(m, "pandas_mask_write");
    API_NEED(path, "pandas_mask_write");
    pn_status s = pn_mask_check(m, X->m.nf, path, 1);
    return api_status(s != PN_OK ? s : pn_mask_write(path, m, X->m.nf, 0));
}
