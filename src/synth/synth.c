/* src/synth/synth.c — template surfaces with checks, and the dataset writer (see synth.h).
 *
 * Surface: grid spacing h = L_est / grid_ratio from the skeleton's typical area scaled by the
 * identity (L = sqrt(2 A / (√3 n)) is the edge of n vertices of equilateral triangles covering area
 * A), a topology check of the polygonised surface (finer grid on failure), L from its area,
 * remeshing to L, topology and quality checks of the result. Shape legend: nv, nf of a template;
 * poses share its F.
 */
#include "synth/synth.h"
#include "synth/field.h"

#include "core/fileio.h"
#include "core/progress.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "mesh/mesh.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

void pn_synth_config_default(pn_synth_config *c, pn_synth_kind kind) {
    memset(c, 0, sizeof *c);
    c->kind = kind;
    c->identities = 6;
    c->poses = 40;
    c->sequences = 4;
    c->frames = 10;
    c->vertices = pn_synth_skeleton_get(kind)->default_vertices;
    c->partials = 5;
    c->remeshed = 3;
    c->seed = 1;
}

static double mesh_area(const pn_mesh *m) {
    double a = 0;
    for (int f = 0; f < m->nf; f++) a += pn_face_area_of(m, f);
    return a;
}

/* NULL when m is what the identity's surface must be, else what is wrong (static text). */
static const char *surface_problem(const pn_mesh *m, const pn_synth_identity *id, double L,
                                   char *buf, size_t n) {
    pn_mesh_topology t;
    if (pn_mesh_topology_compute(&t, m) != PN_OK) return "out of memory checking topology";
    int want_loops = id->skel->open ? 1 : 0;
    if (!t.manifold || !t.oriented || t.n_components != 1 || t.genus != 0 ||
        t.n_boundary_loops != want_loops || t.n_degenerate || t.n_duplicate_faces) {
        snprintf(buf, n,
                 "manifold %d, oriented %d, %d components, genus %d, %d boundary loops "
                 "(want %d), %d degenerate faces",
                 t.manifold, t.oriented, t.n_components, t.genus, t.n_boundary_loops, want_loops,
                 t.n_degenerate);
        return buf;
    }
    pn_synth_quality q;
    pn_synth_quality_of(&q, m, L);
    if (q.min_angle_deg < PN_SYNTH_MIN_ANGLE_DEG || q.min_area_rel < PN_SYNTH_MIN_AREA_REL) {
        snprintf(buf, n, "smallest angle %.2f deg (want >= %g), smallest area %.3f (want >= %g)",
                 q.min_angle_deg, PN_SYNTH_MIN_ANGLE_DEG, q.min_area_rel, PN_SYNTH_MIN_AREA_REL);
        return buf;
    }
    return NULL;
}

pn_status pn_synth_surface(pn_mesh *m, const pn_synth_identity *id, int target_nv, int variant,
                           double *L_out) {
    memset(m, 0, sizeof *m);
    PN_ASSERT(target_nv >= 4 && (variant == 0 || variant == 1));
    static const double shifts[2][3] = {{0.31, 0.17, 0.43}, {0.73, 0.59, 0.11}};
    int n = variant ? (int)lround(1.3 * target_nv) : target_nv;
    double A = id->skel->typical_area * id->scale * id->scale;
    double h = sqrt(2 * A / (sqrt(3.0) * n)) / id->skel->grid_ratio;
    char buf[256];
    const char *why = NULL;
    for (int attempt = 0; attempt < 4; attempt++, h *= 0.8) {
        pn_status s = pn_synth_polygonise(m, id, h, shifts[variant]);
        if (s) return s;
        /* the grid may bridge a narrow gap (a handle) or split a thin part (a second component):
         * check before remeshing, retry on a finer grid */
        pn_mesh_topology t;
        if ((s = pn_mesh_topology_compute(&t, m))) {
            pn_mesh_free(m);
            return s;
        }
        if (t.genus != 0 || t.n_boundary_loops != (id->skel->open ? 1 : 0) || t.n_components != 1) {
            snprintf(buf, sizeof buf,
                     "the polygonised surface has genus %d, %d boundary loops, "
                     "%d components",
                     t.genus, t.n_boundary_loops, t.n_components);
            why = buf;
            pn_mesh_free(m);
            continue;
        }
        /* remeshing lands about 5 % below the equilateral count: aim 5 % above */
        double L = sqrt(2 * mesh_area(m) / (sqrt(3.0) * 1.05 * n));
        if ((s = pn_synth_remesh(m, id, L, 8, PN_SYNTH_MIN_ANGLE_DEG + 5))) return s;
        for (int i = 0; i < 3 * m->nv; i++) m->V[i] = (double)(float)m->V[i];
        if (!(why = surface_problem(m, id, L, buf, sizeof buf))) {
            if (L_out) *L_out = L;
            return PN_OK;
        }
        pn_mesh_free(m);
    }
    return PN_FAIL(PN_ERR_NUMERIC, "synth: %s surface (scale %.4f, %d vertices wanted): %s",
                   id->skel->name, id->scale, n, why);
}

/* ---- dataset --------------------------------------------------------------------------------- */

typedef struct subject_out {
    char id[16];
    int nv, nf, nv_r, nf_r;
    double L, L_r, min_angle, scale;
    pn_status s;
    char err[512];
} subject_out;

typedef struct names {
    const pn_synth_config *c;
    const pn_synth_skeleton *skel;
    int sid_w, pose_w;
} names;

static void subject_id(const names *nm, int i, char *buf, size_t n) {
    snprintf(buf, n, "s%0*d", nm->sid_w, i + 1);
}

/* Name of target k of a subject (named poses, random poses; no sequence frames). */
static void pose_name(const names *nm, int k, char *buf, size_t n) {
    if (k < nm->skel->n_named)
        snprintf(buf, n, "%s", nm->skel->named[k].name);
    else
        snprintf(buf, n, "p%0*d", nm->pose_w, k - nm->skel->n_named);
}

/* Part-restricted poses: number per subject, and the k-th's random pose and part (the parts
 * other than the root bone's, in order, cycling). */
static int n_partials(const names *nm) {
    int n = nm->c->partials < nm->c->poses ? nm->c->partials : nm->c->poses;
    return n > 0 && nm->skel->nparts > 1 ? n : 0;
}
static int partial_part(const names *nm, int k) {
    const int root = nm->skel->bones[0].part, np = nm->skel->nparts - 1;
    int q = k % np;
    return q >= root ? q + 1 : q;
}
static void partial_name(const names *nm, int k, char *buf, size_t n) {
    char pn[64];
    pose_name(nm, nm->skel->n_named + k, pn, sizeof pn);
    snprintf(buf, n, "%.40s-%.16sonly", pn, nm->skel->parts[partial_part(nm, k)]);
}

/* Sequences of subject i: global sequence j lives on subject n-1-(j mod n), as its (j / n)-th. */
static int seq_subject(const names *nm, int j) {
    return nm->c->identities - 1 - j % nm->c->identities;
}

static pn_status write_mesh(const char *dir, const char *sub, const char *sid, const char *name,
                            const pn_mesh *m) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s/%s_%s.ply", dir, sub, sid, name);
    return pn_mesh_write(m, path, NULL, NULL);
}

static pn_status write_labels(const char *dir, const char *sub, const char *sid,
                              const int32_t *label, int nf) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s/%s_parts.npy", dir, sub, sid);
    int64_t shape[1] = {nf};
    return pn_npy_write(path, PN_NPY_INT32, label, 1, shape);
}

static pn_status write_masks(const char *dir, const char *sid, const pn_synth_skeleton *skel,
                             const int32_t *label, int nf) {
    int32_t *idx = pn_malloc_array((size_t)nf + 1, sizeof *idx);
    if (!idx) return PN_ERR_NOMEM;
    pn_status s = PN_OK;
    for (int p = 0; p < skel->nparts && !s; p++) {
        int64_t k = 0;
        for (int f = 0; f < nf; f++)
            if (label[f] == p) idx[k++] = f;
        char path[4096];
        snprintf(path, sizeof path, "%s/masks/%s_%s.npy", dir, sid, skel->parts[p]);
        s = pn_npy_write(path, PN_NPY_INT32, idx, 1, &k);
    }
    pn_free(idx);
    return s;
}

/* Random pose k of subject i (k < poses), or endpoint e of its q-th sequence when poses < 2. */
static void subject_rng(pn_rng *r, const names *nm, int i, int stream) {
    uint64_t key[3] = {nm->c->seed, (uint64_t)i, (uint64_t)stream};
    pn_rng_init(r, pn_hash64(pn_hash64(PN_HASH_INIT, nm->skel->name, strlen(nm->skel->name)), key,
                             sizeof key));
}

static pn_status make_subject(const names *nm, const char *dir, int i, subject_out *o) {
    const pn_synth_config *c = nm->c;
    const pn_synth_skeleton *skel = nm->skel;
    pn_synth_identity id;
    pn_synth_identity_make(&id, skel, c->seed, i);
    subject_id(nm, i, o->id, sizeof o->id);
    o->scale = id.scale;
    pn_mesh rest = {0}, posed = {0}, rrest = {0}, rposed = {0};
    pn_synth_skin skin = {0}, rskin = {0};
    pn_synth_pose *poses = NULL;
    int nt = skel->n_named + c->poses;
    pn_status s = PN_OK;
    char name[64];
    PN_TRY(pn_synth_surface(&rest, &id, c->vertices, 0, &o->L));
    o->nv = rest.nv;
    o->nf = rest.nf;
    pn_synth_quality q;
    pn_synth_quality_of(&q, &rest, o->L);
    o->min_angle = q.min_angle_deg;
    PN_TRY(pn_synth_skin_init(&skin, &rest, &id));
    PN_TRY(pn_mesh_copy(&posed, &rest));
    PN_TRY(write_mesh(dir, "templates", o->id, "rest", &rest));
    PN_TRY(write_labels(dir, "labels", o->id, skin.label, rest.nf));
    PN_TRY(write_masks(dir, o->id, skel, skin.label, rest.nf));
    if (!(poses = pn_malloc_array((size_t)nt + 1, sizeof *poses))) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    pn_rng r;
    subject_rng(&r, nm, i, 0);
    for (int k = 0; k < nt; k++) {
        if (k < skel->n_named)
            pn_synth_pose_named(&poses[k], skel, k);
        else
            pn_synth_pose_random(&poses[k], skel, &r);
    }
    for (int k = 0; k < nt; k++) {
        pn_synth_skin_apply(posed.V, &skin, &rest, &id, &poses[k]);
        for (int v = 0; v < 3 * posed.nv; v++) posed.V[v] = (double)(float)posed.V[v];
        pose_name(nm, k, name, sizeof name);
        PN_TRY(write_mesh(dir, "poses", o->id, name, &posed));
    }
    for (int j = 0, q_ = 0; j < c->sequences; j++) {
        if (seq_subject(nm, j) != i) continue;
        pn_synth_pose a, b, p;
        if (c->poses >= 2) {
            a = poses[skel->n_named + (2 * q_) % c->poses];
            b = poses[skel->n_named + (2 * q_ + 1) % c->poses];
        } else {
            pn_rng rs;
            subject_rng(&rs, nm, i, 1 + q_);
            pn_synth_pose_random(&a, skel, &rs);
            pn_synth_pose_random(&b, skel, &rs);
        }
        for (int f = 0; f < c->frames; f++) {
            pn_synth_pose_lerp(&p, &a, &b, (double)f / (c->frames - 1));
            pn_synth_skin_apply(posed.V, &skin, &rest, &id, &p);
            for (int v = 0; v < 3 * posed.nv; v++) posed.V[v] = (double)(float)posed.V[v];
            snprintf(name, sizeof name, "seq%d-f%02d", q_, f);
            PN_TRY(write_mesh(dir, "poses", o->id, name, &posed));
        }
        q_++;
    }
    for (int k = 0; k < n_partials(nm); k++) {      /* one part's joints rotated, others at rest */
        pn_synth_pose p;
        pn_synth_pose_rest(&p);
        const int part = partial_part(nm, k);
        for (int bn = 0; bn < skel->nbones; bn++)
            if (skel->bones[bn].part == part)
                for (int a = 0; a < 3; a++) p.angles[3 * bn + a] = poses[skel->n_named + k].angles[3 * bn + a];
        pn_synth_skin_apply(posed.V, &skin, &rest, &id, &p);
        for (int v = 0; v < 3 * posed.nv; v++) posed.V[v] = (double)(float)posed.V[v];
        partial_name(nm, k, name, sizeof name);
        PN_TRY(write_mesh(dir, "poses", o->id, name, &posed));
    }
    if (c->remeshed > 0) {
        PN_TRY(pn_synth_surface(&rrest, &id, c->vertices, 1, &o->L_r));
        o->nv_r = rrest.nv;
        o->nf_r = rrest.nf;
        PN_TRY(pn_synth_skin_init(&rskin, &rrest, &id));
        PN_TRY(pn_mesh_copy(&rposed, &rrest));
        PN_TRY(write_mesh(dir, "remeshed", o->id, "rest", &rrest));
        PN_TRY(write_labels(dir, "remeshed", o->id, rskin.label, rrest.nf));
        for (int k = 0; k < c->remeshed && k < nt; k++) {
            pn_synth_skin_apply(rposed.V, &rskin, &rrest, &id, &poses[k]);
            for (int v = 0; v < 3 * rposed.nv; v++) rposed.V[v] = (double)(float)rposed.V[v];
            pose_name(nm, k, name, sizeof name);
            PN_TRY(write_mesh(dir, "remeshed", o->id, name, &rposed));
        }
    }
fail:
    pn_free(poses);
    pn_synth_skin_free(&skin);
    pn_synth_skin_free(&rskin);
    pn_mesh_free(&rest);
    pn_mesh_free(&posed);
    pn_mesh_free(&rrest);
    pn_mesh_free(&rposed);
    if (s) {
        const char *e = pn_last_error();
        snprintf(o->err, sizeof o->err, "%s: %s", o->id, e[0] ? e : pn_status_str(s));
    }
    return s;
}

/* ---- manifest -------------------------------------------------------------------------------- */

static char *dupf(const char *fmt, const char *a, const char *b) {
    char buf[512];
    snprintf(buf, sizeof buf, fmt, a, b);
    return pn_strdup(buf);
}

static int jnum(cJSON *o, const char *k, double v) {
    return cJSON_AddNumberToObject(o, k, v) != NULL;
}
static int jstr(cJSON *o, const char *k, const char *v) {
    return cJSON_AddStringToObject(o, k, v) != NULL;
}

/* The "generator" object: parameters, per-subject statistics, sequence endpoints, remeshed
 * variants.  Returns compact JSON text (free with cJSON_free) or NULL for memory. */
static char *generator_json(const names *nm, const subject_out *out) {
    const pn_synth_config *c = nm->c;
    char a[128], b[128], sid[16];
    cJSON *g = cJSON_CreateObject(), *arr, *o;
    int ok = g && jstr(g, "tool", "pandas synth") && jstr(g, "version", PN_VERSION_STRING) &&
             jstr(g, "skeleton", nm->skel->name) && jnum(g, "seed", (double)c->seed) &&
             jnum(g, "identities", c->identities) && jnum(g, "poses", c->poses) &&
             jnum(g, "sequences", c->sequences) && jnum(g, "frames", c->frames) &&
             jnum(g, "vertices", c->vertices) && jnum(g, "remeshed", c->remeshed) &&
             jnum(g, "partials", c->partials) &&
             jstr(g, "skinning", "linear blend, compact distance weights") &&
             jnum(g, "skin_delta", nm->skel->skin_delta) &&
             jnum(g, "min_angle_deg", PN_SYNTH_MIN_ANGLE_DEG) &&
             jnum(g, "min_area_rel", PN_SYNTH_MIN_AREA_REL);
    arr = ok ? cJSON_AddArrayToObject(g, "named_poses") : NULL;
    for (int k = 0; arr && ok && k < nm->skel->n_named; k++)
        ok = cJSON_AddItemToArray(arr, cJSON_CreateString(nm->skel->named[k].name));
    arr = ok && arr ? cJSON_AddArrayToObject(g, "subject_stats") : NULL;
    for (int i = 0; arr && ok && i < c->identities; i++) {
        ok = (o = cJSON_CreateObject()) && cJSON_AddItemToArray(arr, o) &&
             jstr(o, "id", out[i].id) && jnum(o, "scale", out[i].scale) &&
             jnum(o, "vertices", out[i].nv) && jnum(o, "faces", out[i].nf) &&
             jnum(o, "edge_length", out[i].L) && jnum(o, "min_angle_deg", out[i].min_angle);
    }
    arr = ok && arr ? cJSON_AddArrayToObject(g, "sequence_endpoints") : NULL;
    int *count = pn_calloc((size_t)c->identities, sizeof(int));
    for (int j = 0; count && arr && ok && j < c->sequences; j++) {
        int i = seq_subject(nm, j), q = count[i]++;
        subject_id(nm, i, sid, sizeof sid);
        snprintf(a, sizeof a, "%s-seq%d", sid, q);
        ok = (o = cJSON_CreateObject()) && cJSON_AddItemToArray(arr, o) && jstr(o, "name", a);
        if (ok && c->poses >= 2) {
            char pa[64], pb[64];
            pose_name(nm, nm->skel->n_named + (2 * q) % c->poses, pa, sizeof pa);
            pose_name(nm, nm->skel->n_named + (2 * q + 1) % c->poses, pb, sizeof pb);
            snprintf(a, sizeof a, "poses/%s_%s.ply", sid, pa);
            snprintf(b, sizeof b, "poses/%s_%s.ply", sid, pb);
            ok = jstr(o, "from", a) && jstr(o, "to", b);
        }
    }
    ok = ok && count;
    pn_free(count);
    arr = ok && arr ? cJSON_AddArrayToObject(g, "partial_poses") : NULL;   /* same on every subject */
    for (int k = 0; arr && ok && k < n_partials(nm); k++) {
        char pa[64], pb[64];
        partial_name(nm, k, pa, sizeof pa);
        pose_name(nm, nm->skel->n_named + k, pb, sizeof pb);
        ok = (o = cJSON_CreateObject()) && cJSON_AddItemToArray(arr, o) && jstr(o, "target", pa) &&
             jstr(o, "full", pb) && jstr(o, "part", nm->skel->parts[partial_part(nm, k)]);
    }
    arr = ok && arr && c->remeshed > 0 ? cJSON_AddArrayToObject(g, "remeshed_variants") : NULL;
    for (int i = 0; arr && ok && i < c->identities; i++) {
        ok = (o = cJSON_CreateObject()) && cJSON_AddItemToArray(arr, o) &&
             jstr(o, "subject", out[i].id);
        char r[128];
        snprintf(a, sizeof a, "remeshed/%s_rest.ply", out[i].id);
        snprintf(b, sizeof b, "remeshed/%s_parts.npy", out[i].id);
        snprintf(r, sizeof r, "templates/%s_rest.ply", out[i].id);
        ok = ok && jstr(o, "template", a) && jstr(o, "of", r) && jstr(o, "labels", b) &&
             jnum(o, "vertices", out[i].nv_r) && jnum(o, "faces", out[i].nf_r);
        cJSON *t = ok ? cJSON_AddObjectToObject(o, "targets") : NULL;
        for (int k = 0; t && ok && k < c->remeshed && k < nm->skel->n_named + c->poses; k++) {
            char pn[64];
            pose_name(nm, k, pn, sizeof pn);
            snprintf(a, sizeof a, "poses/%s_%s.ply", out[i].id, pn);
            snprintf(b, sizeof b, "remeshed/%s_%s.ply", out[i].id, pn);
            ok = jstr(t, a, b);
        }
        ok = ok && t;
    }
    char *text = ok ? cJSON_PrintUnformatted(g) : NULL;
    cJSON_Delete(g);
    return text;
}

static pn_status write_manifest(const names *nm, const char *dir, const subject_out *out) {
    const pn_synth_config *c = nm->c;
    const pn_synth_skeleton *skel = nm->skel;
    pn_dataset d;
    memset(&d, 0, sizeof d);
    pn_status s = PN_ERR_NOMEM;
    char buf[256], pn[64], path[4096];
    int nt = skel->n_named + c->poses, n = c->identities;
    snprintf(buf, sizeof buf, "synth-%s", skel->name);
    d.name = pn_strdup(buf);
    d.units = pn_strdup("m");
    d.templates_dir = pn_strdup("templates");
    d.targets_dir = pn_strdup("poses");
    d.subjects = pn_calloc((size_t)n, sizeof *d.subjects);
    d.sequences = pn_calloc((size_t)c->sequences + 1, sizeof *d.sequences);
    d.parts = pn_calloc((size_t)skel->nparts, sizeof *d.parts);
    d.masks = pn_calloc((size_t)(skel->nparts * n), sizeof *d.masks);
    int *count = pn_calloc((size_t)n, sizeof(int));
    if (!d.name || !d.units || !d.templates_dir || !d.targets_dir || !d.subjects || !d.sequences ||
        !d.parts || !d.masks || !count)
        goto fail;
    d.n_subjects = n;
    for (int j = 0; j < c->sequences; j++) count[seq_subject(nm, j)]++;
    for (int i = 0; i < n; i++) {
        pn_dataset_subject *sub = &d.subjects[i];
        sub->split = PN_SPLIT_NONE;
        int nseq = count[i], ntot = nt + nseq * c->frames + n_partials(nm);
        if (!(sub->id = pn_strdup(out[i].id))) goto fail;
        if (!(sub->tmpl.path = dupf("templates/%s_%s.ply", out[i].id, "rest"))) goto fail;
        if (!(sub->tmpl.name = dupf("%s_%s", out[i].id, "rest"))) goto fail;
        if (!(sub->labels = dupf("labels/%s_%s.npy", out[i].id, "parts"))) goto fail;
        if (!(sub->targets = pn_calloc((size_t)ntot + 1, sizeof *sub->targets))) goto fail;
        sub->n_targets = ntot;
        for (int k = 0; k < ntot; k++) {
            if (k < nt)
                pose_name(nm, k, pn, sizeof pn);
            else if (k < nt + nseq * c->frames)
                snprintf(pn, sizeof pn, "seq%d-f%02d", (k - nt) / c->frames, (k - nt) % c->frames);
            else
                partial_name(nm, k - nt - nseq * c->frames, pn, sizeof pn);
            if (!(sub->targets[k].path = dupf("poses/%s_%s.ply", out[i].id, pn))) goto fail;
            if (!(sub->targets[k].name = dupf("%s_%s", out[i].id, pn))) goto fail;
        }
    }
    pn_dataset_generate_splits(&d);
    memset(count, 0, (size_t)n * sizeof(int));
    for (int j = 0; j < c->sequences; j++) {
        int i = seq_subject(nm, j), q = count[i]++;
        pn_dataset_sequence *sq = &d.sequences[d.n_sequences++];
        snprintf(buf, sizeof buf, "seq%d", q);
        if (!(sq->name = dupf("%s-%s", out[i].id, buf)) || !(sq->subject_id = pn_strdup(out[i].id)))
            goto fail;
        sq->subject = i;
        if (!(sq->frames = pn_calloc((size_t)c->frames, sizeof *sq->frames))) goto fail;
        sq->n_frames = c->frames;
        for (int f = 0; f < c->frames; f++) {
            snprintf(buf, sizeof buf, "seq%d-f%02d", q, f);
            if (!(sq->frames[f].file = dupf("poses/%s_%s.ply", out[i].id, buf))) goto fail;
            sq->frames[f].t = (double)f / (c->frames - 1);
            sq->frames[f].target = nt + q * c->frames + f;
        }
    }
    for (int p = 0; p < skel->nparts; p++) {
        if (!(d.parts[p] = pn_strdup(skel->parts[p]))) goto fail;
        d.n_parts++;
    }
    for (int p = 0; p < skel->nparts; p++)
        for (int i = 0; i < n; i++) {
            pn_dataset_mask *mk = &d.masks[d.n_masks++];
            if (!(mk->name = pn_strdup(skel->parts[p])) ||
                !(mk->subject_id = pn_strdup(out[i].id)) ||
                !(mk->file = dupf("masks/%s_%s.npy", out[i].id, skel->parts[p])))
                goto fail;
        }
    char *g = generator_json(nm, out);
    if (!g) goto fail;
    d.generator_json = pn_strdup(g);
    cJSON_free(g);
    if (!d.generator_json) goto fail;
    snprintf(path, sizeof path, "%s/dataset.json", dir);
    s = pn_manifest_write(&d, path);
fail:
    if (s == PN_ERR_NOMEM) s = PN_FAIL(PN_ERR_NOMEM, "synth: out of memory writing the manifest");
    pn_free(count);
    pn_dataset_free(&d);
    return s;
}

pn_status pn_synth_generate(const pn_synth_config *c, const char *out_dir) {
    if (c->identities < 1 || c->poses < 0 || c->sequences < 0 || c->frames < 2 ||
        c->vertices < 100 || c->remeshed < 0 || c->seed >= ((uint64_t)1 << 53))
        return PN_FAIL(PN_ERR_INVALID,
                       "synth: bad configuration (identities %d >= 1, poses %d >= 0, "
                       "sequences %d >= 0, frames %d >= 2, vertices %d >= 100, seed < 2^53)",
                       c->identities, c->poses, c->sequences, c->frames, c->vertices);
    names nm = {c, pn_synth_skeleton_get(c->kind), 2, 3};
    while (c->identities >= 100 && nm.sid_w < 9 && c->identities > (int)pow(10, nm.sid_w))
        nm.sid_w++;
    while (c->poses > (int)pow(10, nm.pose_w) && nm.pose_w < 9) nm.pose_w++;
    static const char *const subdirs[] = {"", "templates", "poses", "labels", "masks", "remeshed"};
    char path[4096];
    pn_status s;
    for (int k = 0; k < 6; k++) {
        if (k == 5 && c->remeshed == 0) continue;
        snprintf(path, sizeof path, "%s/%s", out_dir, subdirs[k]);
        if ((s = pn_mkdir_p(path))) return s;
    }
    subject_out *out = pn_calloc((size_t)c->identities, sizeof *out);
    if (!out) return PN_FAIL(PN_ERR_NOMEM, "synth: out of memory");
    pn_progress pr;
    if (c->progress) pn_progress_init(&pr, "synth", c->identities);
    int done = 0;
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < c->identities; i++) {
        out[i].s = make_subject(&nm, out_dir, i, &out[i]);
#pragma omp critical(pn_synth_progress)
        {
            done++;
            if (c->progress) pn_progress_update(&pr, done, NULL);
        }
    }
    if (c->progress) pn_progress_finish(&pr, NULL);
    s = PN_OK;
    for (int i = 0; i < c->identities && !s; i++)
        if (out[i].s) s = PN_FAIL(out[i].s, "%s", out[i].err);
    if (!s) s = write_manifest(&nm, out_dir, out);
    pn_free(out);
    return s;
}
