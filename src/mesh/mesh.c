/* src/mesh/mesh.c — mesh allocation, copy, validation, reading/writing by format, sets. */
#include "mesh/mesh.h"
#include "core/fileio.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

pn_status pn_mesh_alloc(pn_mesh *m, int nv, int nf, int with_color) {
    memset(m, 0, sizeof *m);
    PN_ASSERT(nv >= 0 && nf >= 0);
    m->V = pn_calloc((size_t)nv * 3, sizeof *m->V);
    m->F = pn_calloc((size_t)nf * 3, sizeof *m->F);
    m->vcolor = with_color ? pn_calloc((size_t)nv * 3, 1) : NULL;
    if (!m->V || !m->F || (with_color && !m->vcolor)) { pn_mesh_free(m); return PN_ERR_NOMEM; }
    m->nv = nv;
    m->nf = nf;
    return PN_OK;
}

void pn_mesh_free(pn_mesh *m) {
    if (!m) return;
    pn_free(m->V);
    pn_free(m->F);
    pn_free(m->vcolor);
    memset(m, 0, sizeof *m);
}

pn_status pn_mesh_copy(pn_mesh *dst, const pn_mesh *src) {
    pn_status s = pn_mesh_alloc(dst, src->nv, src->nf, src->vcolor != NULL);
    if (s != PN_OK) return s;
    memcpy(dst->V, src->V, (size_t)src->nv * 3 * sizeof *src->V);
    memcpy(dst->F, src->F, (size_t)src->nf * 3 * sizeof *src->F);
    if (src->vcolor) memcpy(dst->vcolor, src->vcolor, (size_t)src->nv * 3);
    dst->n_polygons = src->n_polygons;
    return PN_OK;
}

pn_status pn_mesh_validate(const pn_mesh *m, const char *name) {
    if (m->nv < 1) return PN_FAIL(PN_ERR_FORMAT, "%s: mesh has no vertices", name);
    if (m->nf < 1) return PN_FAIL(PN_ERR_FORMAT, "%s: mesh has no faces", name);
    for (int i = 0; i < m->nv; i++)
        for (int k = 0; k < 3; k++)
            if (!isfinite(m->V[3 * i + k]))
                return PN_FAIL(PN_ERR_FORMAT, "%s: vertex %d: coordinate %c is %s", name, i,
                               "xyz"[k], isnan(m->V[3 * i + k]) ? "NaN" : "infinite");
            else if (fabs(m->V[3 * i + k]) > PN_MESH_MAX_COORD)
                return PN_FAIL(PN_ERR_FORMAT, "%s: vertex %d: coordinate %c is %g, beyond +-%g "
                               "(products of squared lengths overflow)", name, i, "xyz"[k],
                               m->V[3 * i + k], PN_MESH_MAX_COORD);
    for (int f = 0; f < m->nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t v = m->F[3 * f + k];
            if (v < 0 || v >= m->nv)
                return PN_FAIL(PN_ERR_FORMAT, "%s: face %d: vertex index %ld out of range [0, %d)",
                               name, f, (long)v, m->nv);
        }
    return PN_OK;
}

static int ends_with_ci(const char *s, const char *suffix) {
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcasecmp(s + a - b, suffix) == 0;
}

pn_status pn_mesh_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size) {
    memset(m, 0, sizeof *m);
    if (size >= 4 && !memcmp(data, "ply", 3) && (data[3] == '\n' || data[3] == '\r'))
        return pn_ply_parse(m, name, data, size);
    if (ends_with_ci(name, ".obj")) return pn_obj_parse(m, name, data, size);
    if (ends_with_ci(name, ".ply"))
        return PN_FAIL(PN_ERR_FORMAT, "%s: not a PLY file (it does not start with \"ply\")", name);
    return PN_FAIL(PN_ERR_FORMAT,
                   "%s: unknown mesh format (expected a PLY file, or an OBJ file named *.obj)",
                   name);
}

pn_status pn_mesh_read(pn_mesh *m, const char *path) {
    unsigned char *data;
    size_t size;
    memset(m, 0, sizeof *m);
    pn_status s = pn_read_file(path, PN_MESH_MAX_FILE_BYTES, &data, &size);
    if (s != PN_OK) return s;
    s = pn_mesh_parse(m, path, data, size);
    pn_free(data);
    return s;
}

pn_status pn_mesh_write(const pn_mesh *m, const char *path, const uint8_t *vcolor,
                        const uint8_t *fcolor) {
    if (ends_with_ci(path, ".obj")) {   /* colours as `v x y z r g b` */
        pn_mesh c = *m;
        if (vcolor) c.vcolor = (uint8_t *)vcolor;
        return pn_obj_write(&c, path);
    }
    if (ends_with_ci(path, ".ply")) return pn_ply_write(m, path, vcolor ? vcolor : m->vcolor, fcolor);
    return PN_FAIL(PN_ERR_INVALID, "%s: cannot choose a mesh format (name it *.ply or *.obj)", path);
}

/* ---- sets --------------------------------------------------------------------------------- */

int pn_mesh_registered(const pn_mesh *a, const pn_mesh *b) {
    return a->nv == b->nv && a->nf == b->nf &&
           (a->F == b->F || !memcmp(a->F, b->F, (size_t)a->nf * 3 * sizeof *a->F));
}

pn_status pn_mesh_same_connectivity(const pn_mesh *a, const pn_mesh *b, const char *name_b) {
    if (b->nv != a->nv)
        return PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, expected %d (not registered to the "
                       "first mesh)", name_b, b->nv, a->nv);
    if (b->nf != a->nf)
        return PN_FAIL(PN_ERR_INVALID, "%s: %d faces, expected %d (not registered to the first "
                       "mesh)", name_b, b->nf, a->nf);
    for (int f = 0; f < a->nf; f++) {
        const int32_t *p = a->F + 3 * f, *q = b->F + 3 * f;
        if (p[0] != q[0] || p[1] != q[1] || p[2] != q[2])
            return PN_FAIL(PN_ERR_INVALID, "%s: face %d is (%ld %ld %ld), expected (%ld %ld %ld) "
                           "(same counts, different connectivity)", name_b, f, (long)q[0],
                           (long)q[1], (long)q[2], (long)p[0], (long)p[1], (long)p[2]);
    }
    return PN_OK;
}

void pn_mesh_set_free(pn_mesh_set *set) {
    if (!set) return;
    for (int i = 0; i < set->n; i++) {
        if (set->meshes) pn_mesh_free(&set->meshes[i]);
        if (set->paths) pn_free(set->paths[i]);
    }
    pn_free(set->meshes);
    pn_free(set->paths);
    memset(set, 0, sizeof *set);
}

pn_status pn_mesh_set_read(pn_mesh_set *set, const char *const *paths, int n) {
    pn_status s = PN_OK;
    memset(set, 0, sizeof *set);
    if (n < 1) return PN_FAIL(PN_ERR_INVALID, "mesh set: no files given");
    set->meshes = pn_calloc((size_t)n, sizeof *set->meshes);
    set->paths = pn_calloc((size_t)n, sizeof *set->paths);
    if (!set->meshes || !set->paths) { s = PN_ERR_NOMEM; goto fail; }
    set->n = n;
    for (int i = 0; i < n; i++) {
        if (!(set->paths[i] = pn_strdup(paths[i]))) { s = PN_ERR_NOMEM; goto fail; }
        PN_TRY(pn_mesh_read(&set->meshes[i], paths[i]));
        if (i > 0) PN_TRY(pn_mesh_same_connectivity(&set->meshes[0], &set->meshes[i], paths[i]));
    }
    return PN_OK;
fail:
    pn_mesh_set_free(set);
    return s;
}
