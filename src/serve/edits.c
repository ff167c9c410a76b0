/* src/serve/edits.c — the editing requests of a session: one JSON edit description (see
 * docs/serve.md) decoded into vertices (raw Float32Array), exported as a mesh (PLY/OBJ) or a mask
 * (.npy, pn_mask_write: the rules of `pandas mask`), or turned into the `pandas` command line
 * that reproduces it; and part / named-mask fills from the dataset.
 *
 * Every field is checked before use: unknown op or mode, a code id the session does not hold, a
 * mask of the wrong size, an index out of range, a weight outside [0, 1], a non-finite number
 * -> 400 with the reason.  Soft masks are cached per session (key: the mask and the width).
 */
#include "serve/serve_impl.h"

#include <cjson/cJSON.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { OP_PARTIAL, OP_DEFORM, OP_TRANSFER, OP_MIX, OP_STATS };

typedef struct edit_req {
    int              op;
    pn_edit_mode     mode;
    pn_edit_frame    frame;             /* masked parts (edit/frame.h) */
    double           alpha, soft, c;
    int              k;                 /* stats: 0 = mean, 1.. = mode */
    const srv_code  *target, *from;
    int              n_layers;          /* mix; other ops use layer 0 for their mask */
    const srv_code  *layer_code[PN_SERVE_MAX_LAYERS];
    double          *mask[PN_SERVE_MAX_LAYERS];   /* as sent (owned), NULL = everywhere */
    const double    *eff[PN_SERVE_MAX_LAYERS];    /* softened (cache) or = mask */
    int              n_stats;
    const srv_code **stats;             /* owned array */
} edit_req;

static void req_free(edit_req *q) {
    for (int i = 0; i < PN_SERVE_MAX_LAYERS; i++) pn_free(q->mask[i]);
    pn_free(q->stats);
    memset(q, 0, sizeof *q);
}

static const srv_code *find_code(const srv_session *ss, const char *id) {
    for (int i = 0; i < ss->n_codes; i++)
        if (!strcmp(ss->codes[i].id, id)) return &ss->codes[i];
    return NULL;
}

static int get_code(const srv_session *ss, const cJSON *o, const char *key, int required,
                    const srv_code **out, pn_serve_response *r) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    *out = NULL;
    if (!v || cJSON_IsNull(v)) {
        if (required) srv_error(r, 400, "\"%s\": a pose code is required (POST codes first)", key);
        return required;
    }
    if (!cJSON_IsString(v)) { srv_error(r, 400, "\"%s\" must be a code id string", key); return 1; }
    if (!(*out = find_code(ss, v->valuestring))) {
        srv_error(r, 400, "\"%s\": the session has no pose code '%.40s'", key, v->valuestring);
        return 1;
    }
    return 0;
}

/* A number field in [lo, hi] (default def when absent). */
static int get_num(const cJSON *o, const char *key, double lo, double hi, double def, double *out,
                   pn_serve_response *r) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!v || cJSON_IsNull(v)) { *out = def; return 0; }
    if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
        srv_error(r, 400, "\"%s\" must be a finite number", key);
        return 1;
    }
    if (v->valuedouble < lo || v->valuedouble > hi) {
        srv_error(r, 400, "\"%s\" = %g is outside [%g, %g]", key, v->valuedouble, lo, hi);
        return 1;
    }
    *out = v->valuedouble;
    return 0;
}

/* "mask": null | {"faces": [face indices]} | {"weights": [nf values in [0, 1]]}.  *m = NULL for
 * null / absent (the whole mesh). */
static int parse_mask(const cJSON *v, int nf, double **m, pn_serve_response *r) {
    *m = NULL;
    if (!v || cJSON_IsNull(v)) return 0;
    const cJSON *faces = cJSON_IsObject(v) ? cJSON_GetObjectItemCaseSensitive(v, "faces") : NULL;
    const cJSON *w = cJSON_IsObject(v) ? cJSON_GetObjectItemCaseSensitive(v, "weights") : NULL;
    if (!cJSON_IsArray(faces) && !cJSON_IsArray(w)) {
        srv_error(r, 400, "mask: give {\"faces\": [indices]} or {\"weights\": [%d values]}", nf);
        return 1;
    }
    double *x = pn_calloc((size_t)nf, sizeof *x);
    if (!x) { srv_error(r, 500, "out of memory"); return 1; }
    int i = 0;
    const cJSON *e;
    if (cJSON_IsArray(faces)) {
        cJSON_ArrayForEach(e, faces) {
            double f = cJSON_IsNumber(e) ? e->valuedouble : NAN;
            if (!(f >= 0 && f < nf) || f != floor(f)) {
                srv_error(r, 400, "mask: faces[%d] is not a face index in [0, %d)", i, nf);
                pn_free(x);
                return 1;
            }
            x[(int)f] = 1;
            i++;
        }
    } else {
        int n = cJSON_GetArraySize(w);
        if (n != nf) {
            srv_error(r, 400, "mask: %d weights, the source has %d faces", n, nf);
            pn_free(x);
            return 1;
        }
        cJSON_ArrayForEach(e, w) {
            double f = cJSON_IsNumber(e) ? e->valuedouble : NAN;
            if (!(f >= 0 && f <= 1)) {
                srv_error(r, 400, "mask: weights[%d] is not a number in [0, 1]", i);
                pn_free(x);
                return 1;
            }
            x[i++] = f;
        }
    }
    if (pn_mask_check(x, nf, "mask", 0) != PN_OK) {
        srv_error(r, 400, "%s", pn_last_error());
        pn_free(x);
        return 1;
    }
    *m = x;
    return 0;
}

/* The softened mask (cached), or m itself when soft = 0. */
static const double *soft_mask(srv_session *ss, const double *m, double soft, pn_serve_response *r) {
    if (!m || soft <= 0) return m;
    const int nf = ss->S.X.nf;
    uint64_t key = pn_hash64(0xcbf29ce484222325ULL, m, (size_t)nf * sizeof *m);
    key = pn_hash64(key, &soft, sizeof soft) | 1;
    for (int i = 0; i < SRV_MASK_CACHE; i++)
        if (ss->cache[i].key == key && ss->cache[i].m) return ss->cache[i].m;
    srv_mask_cache *c = &ss->cache[ss->cache_next];
    ss->cache_next = (ss->cache_next + 1) % SRV_MASK_CACHE;
    if (!c->m) c->m = pn_malloc_array((size_t)nf, sizeof *c->m);
    c->key = 0;
    if (!c->m) { srv_error(r, 500, "out of memory"); return NULL; }
    if (pn_mask_soften(&ss->S.X, m, soft, c->m) != PN_OK) {
        srv_error(r, 400, "soft mask: %s", pn_last_error());
        return NULL;
    }
    c->key = key;
    return c->m;
}

static int parse_req(srv_session *ss, const cJSON *o, edit_req *q, pn_serve_response *r) {
    memset(q, 0, sizeof *q);
    if (!o) { srv_error(r, 400, "the body must be a JSON edit description"); return 1; }
    const int nf = ss->S.X.nf;
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, "op");
    const char *op = cJSON_IsString(v) ? v->valuestring : v ? NULL : "partial";
    if (!op) { srv_error(r, 400, "\"op\" must be a string"); return 1; }
    if (!strcmp(op, "partial")) q->op = OP_PARTIAL;
    else if (!strcmp(op, "deform")) q->op = OP_DEFORM;
    else if (!strcmp(op, "transfer")) q->op = OP_TRANSFER;
    else if (!strcmp(op, "mix")) q->op = OP_MIX;
    else if (!strcmp(op, "stats")) q->op = OP_STATS;
    else { srv_error(r, 400, "\"op\": '%.40s' is not partial, deform, transfer, mix or stats", op); return 1; }
    v = cJSON_GetObjectItemCaseSensitive(o, "mode");
    const char *mode = cJSON_IsString(v) ? v->valuestring : v && !cJSON_IsNull(v) ? NULL
                       : q->op == OP_DEFORM ? "plain" : "residual";
    if (mode && !strcmp(mode, "residual")) q->mode = PN_EDIT_RESIDUAL;
    else if (mode && !strcmp(mode, "plain")) q->mode = PN_EDIT_PLAIN;
    else { srv_error(r, 400, "\"mode\" must be \"residual\" or \"plain\""); return 1; }
    v = cJSON_GetObjectItemCaseSensitive(o, "frame");
    const char *frame = cJSON_IsString(v) ? v->valuestring : v && !cJSON_IsNull(v) ? NULL : "parent";
    if (frame && !strcmp(frame, "parent")) q->frame = PN_EDIT_FRAME_PARENT;
    else if (frame && !strcmp(frame, "world")) q->frame = PN_EDIT_FRAME_WORLD;
    else { srv_error(r, 400, "\"frame\" must be \"parent\" or \"world\""); return 1; }
    if (get_num(o, "soft", 0, 1e6, 0, &q->soft, r)) return 1;
    if (q->op == OP_MIX) {
        const cJSON *layers = cJSON_GetObjectItemCaseSensitive(o, "layers"), *e;
        int n = cJSON_IsArray(layers) ? cJSON_GetArraySize(layers) : -1;
        if (n < 1 || n > PN_SERVE_MAX_LAYERS) {
            srv_error(r, 400, "mix: \"layers\" must be an array of 1 to %d {target, mask}",
                      PN_SERVE_MAX_LAYERS);
            return 1;
        }
        cJSON_ArrayForEach(e, layers) {
            if (!cJSON_IsObject(e)) { srv_error(r, 400, "mix: layers[%d] is not an object", q->n_layers); return 1; }
            if (get_code(ss, e, "target", 1, &q->layer_code[q->n_layers], r)) return 1;
            if (parse_mask(cJSON_GetObjectItemCaseSensitive(e, "mask"), nf, &q->mask[q->n_layers], r))
                return 1;
            q->n_layers++;
        }
    } else {
        q->n_layers = 1;
        if (parse_mask(cJSON_GetObjectItemCaseSensitive(o, "mask"), nf, &q->mask[0], r)) return 1;
    }
    if (q->op == OP_PARTIAL || q->op == OP_TRANSFER || q->op == OP_DEFORM) {
        if (get_code(ss, o, "target", 1, &q->target, r)) return 1;
        if (q->op == OP_PARTIAL && get_code(ss, o, "from", 0, &q->from, r)) return 1;
        if (get_num(o, "alpha", -10, 10, 1, &q->alpha, r)) return 1;
        if (q->op == OP_TRANSFER && !q->target->pose_src_cmd) {
            srv_error(r, 400, "transfer: code %s was not encoded with a \"pose_source\"", q->target->id);
            return 1;
        }
        if (q->op == OP_DEFORM && q->mask[0]) { srv_error(r, 400, "deform takes no mask (use partial)"); return 1; }
    }
    if (q->op == OP_STATS) {
        const cJSON *codes = cJSON_GetObjectItemCaseSensitive(o, "codes"), *e;
        int n = cJSON_IsArray(codes) ? cJSON_GetArraySize(codes) : -1;
        if (n < 1 || n > PN_SERVE_MAX_CODES) {
            srv_error(r, 400, "stats: \"codes\" must be an array of 1 to %d code ids", PN_SERVE_MAX_CODES);
            return 1;
        }
        q->stats = pn_calloc((size_t)n, sizeof *q->stats);
        if (!q->stats) { srv_error(r, 500, "out of memory"); return 1; }
        cJSON_ArrayForEach(e, codes) {
            if (!cJSON_IsString(e) || !(q->stats[q->n_stats] = find_code(ss, e->valuestring))) {
                srv_error(r, 400, "stats: codes[%d] is not a code of this session", q->n_stats);
                return 1;
            }
            q->n_stats++;
        }
        double k;
        if (get_num(o, "k", 0, 10000, 0, &k, r)) return 1;
        if (k != floor(k)) { srv_error(r, 400, "\"k\" must be an integer (0 = mean)"); return 1; }
        q->k = (int)k;
        if (get_num(o, "c", -100, 100, 0, &q->c, r)) return 1;
    }
    for (int i = 0; i < q->n_layers; i++)
        if (q->mask[i] && !(q->eff[i] = soft_mask(ss, q->mask[i], q->soft, r))) return 1;
    return 0;
}

/* V (nv x 3) of the edit. */
static int decode(srv_session *ss, const edit_req *q, double *V, pn_serve_response *r) {
    pn_edit *e = &ss->S.e;
    pn_status st = PN_OK;
    e->frame = q->frame;
    switch (q->op) {
    case OP_DEFORM:
        st = pn_edit_partial(e, NULL, q->target->z, q->alpha, NULL, q->mode, V);
        break;
    case OP_PARTIAL:
    case OP_TRANSFER:
        st = pn_edit_partial(e, q->from ? q->from->z : NULL, q->target->z, q->alpha, q->eff[0],
                             q->mode, V);
        break;
    case OP_MIX: {
        const pn_real *codes[PN_SERVE_MAX_LAYERS];
        for (int i = 0; i < q->n_layers; i++) codes[i] = q->layer_code[i]->z;
        st = pn_edit_mix(e, q->n_layers, codes, q->eff, q->mode, V);
        break;
    }
    case OP_STATS: {
        const int r_ = e->r, n = q->n_stats;
        pn_real *Z = pn_malloc_array((size_t)n * (size_t)r_ + (size_t)r_, sizeof *Z);
        if (!Z) { srv_error(r, 500, "out of memory"); return 1; }
        for (int j = 0; j < n; j++) memcpy(Z + (long)j * r_, q->stats[j]->z, (size_t)r_ * sizeof *Z);
        pn_edit_stats sts;
        memset(&sts, 0, sizeof sts);
        if ((st = pn_edit_stats_compute(&sts, Z, n, r_)) == PN_OK) {
            if (q->k > sts.k) {
                srv_error(r, 400, "stats: mode %d asked, %d poses give %d modes", q->k, n, sts.k);
                pn_edit_stats_free(&sts);
                pn_free(Z);
                return 1;
            }
            pn_real *z = Z + (long)n * r_;
            pn_edit_stats_sample(&sts, q->k - 1, q->c, z);
            st = pn_edit_partial(e, NULL, z, 1.0, q->eff[0], q->mode, V);
            pn_edit_stats_free(&sts);
        }
        pn_free(Z);
        break;
    }
    }
    if (st != PN_OK) { srv_error(r, 500, "decode: %s", pn_last_error()); return 1; }
    return 0;
}

/* ---- command lines ------------------------------------------------------------------------- */

typedef struct sbuf { char *p; size_t n, cap; int oom; } sbuf;

static void sb_add(sbuf *b, const char *s) {
    size_t l = strlen(s);
    if (b->oom) return;
    if (b->n + l + 1 > b->cap) {
        size_t c = b->cap ? b->cap : 256;
        while (c < b->n + l + 1) c *= 2;
        char *np = pn_realloc(b->p, c);
        if (!np) { b->oom = 1; return; }
        b->p = np;
        b->cap = c;
    }
    memcpy(b->p + b->n, s, l + 1);
    b->n += l;
}

/* " ARG", shell-quoted when it holds anything but [A-Za-z0-9_./:=,+@%-]. */
static void sb_arg(sbuf *b, const char *a) {
    int plain = *a != 0;
    for (const char *p = a; *p && plain; p++)
        plain = strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_./:=,+@%-", *p) != NULL;
    sb_add(b, " ");
    if (plain) { sb_add(b, a); return; }
    sb_add(b, "'");
    for (const char *p = a; *p; p++) {
        char c[2] = {*p, 0};
        sb_add(b, *p == '\'' ? "'\\''" : c);
    }
    sb_add(b, "'");
}

static void sb_opt(sbuf *b, const char *opt, const char *val) {
    sb_arg(b, opt);
    sb_arg(b, val);
}

/* alpha = p / q with q <= 100 (an exact step of --steps q + 1); 0 when it is not such a value. */
static int alpha_steps(double alpha, int *steps, int *index) {
    if (alpha == 1) { *steps = 1; *index = 0; return 1; }
    if (!(alpha >= 0 && alpha <= 1)) return 0;
    for (int q = 1; q <= 100; q++) {
        double p = alpha * q;
        if (fabs(p - floor(p + 0.5)) < 1e-9) {
            *steps = q + 1;
            *index = (int)floor(p + 0.5);
            return 1;
        }
    }
    return 0;
}

static void command_line(pn_server *s, srv_session *ss, const edit_req *q, pn_serve_response *r) {
    sbuf b = {0};
    char num[64], result[128] = "";
    cJSON *o = cJSON_CreateObject(), *files = cJSON_AddArrayToObject(o, "mask_files");
    const char *note = NULL;
    static const char *const opname[] = {"partial", "deform", "transfer", "mix", "stats"};
    const char *cmd = q->op == OP_PARTIAL && !q->mask[0] ? "interp" : opname[q->op];
    sb_add(&b, "pandas");
    sb_arg(&b, cmd);
    sb_opt(&b, "--model", s->model_path);
    sb_opt(&b, "--source", ss->source_cmd);
    if (s->cfg.cache_dir) sb_opt(&b, "--cache", s->cfg.cache_dir);
    if (q->op == OP_TRANSFER) sb_opt(&b, "--pose-source", q->target->pose_src_cmd);
    if (q->op == OP_MIX) {
        for (int i = 0; i < q->n_layers; i++) {
            sb_opt(&b, "--pose", q->layer_code[i]->target_cmd);
            if (q->mask[i]) {
                snprintf(num, sizeof num, "mask_%d.npy", i + 1);
                sb_opt(&b, "--mask", num);
                cJSON_AddItemToArray(files, cJSON_CreateString(num));
            }
        }
    } else if (q->op != OP_STATS) {
        sb_opt(&b, "--target", q->target->target_cmd);
        if (q->from) sb_opt(&b, "--from", q->from->target_cmd);
    }
    if (q->op != OP_MIX && q->mask[0]) {
        sb_opt(&b, "--mask", "mask.npy");
        cJSON_AddItemToArray(files, cJSON_CreateString("mask.npy"));
    }
    if (q->soft > 0 && cJSON_GetArraySize(files) > 0) {
        snprintf(num, sizeof num, "%.17g", q->soft);
        sb_opt(&b, "--soft", num);
    }
    sb_arg(&b, q->mode == PN_EDIT_PLAIN ? "--plain" : "--residual");
    if (q->frame == PN_EDIT_FRAME_WORLD && q->op != OP_DEFORM) sb_opt(&b, "--frame", "world");
    if (q->op == OP_PARTIAL || q->op == OP_TRANSFER || q->op == OP_DEFORM) {
        int steps, index;
        if (alpha_steps(q->alpha, &steps, &index)) {
            snprintf(num, sizeof num, "%d", steps);
            if (q->op != OP_DEFORM || steps != 1) sb_opt(&b, "--steps", num);
            snprintf(result, sizeof result, "edit/%s_%03d.ply", cmd, index);
            if (q->op == OP_DEFORM && steps != 1) {
                note = "deform has no --steps: use partial/interp for alpha < 1";
            }
        } else {
            note = "alpha is not k/N for N <= 100 in [0, 1]: no command gives exactly this step";
        }
    } else if (q->op == OP_MIX) {
        snprintf(result, sizeof result, "edit/mix.ply");
    } else {
        if (q->k == 0 || q->c == 0) {
            sb_opt(&b, "--modes", "0");
            snprintf(result, sizeof result, "edit/mean.ply");
        } else {
            snprintf(num, sizeof num, "%d", q->k);
            sb_opt(&b, "--modes", num);
            snprintf(num, sizeof num, "%.17g", fabs(q->c));
            sb_opt(&b, "--sigmas", num);
            sb_opt(&b, "--samples", "3");
            snprintf(result, sizeof result, "edit/mode_%d_%02d.ply", q->k, q->c > 0 ? 2 : 0);
        }
    }
    sb_opt(&b, "--out", "edit/");
    if (q->op == OP_STATS)
        for (int j = 0; j < q->n_stats; j++) sb_arg(&b, q->stats[j]->target_cmd);
    if (b.oom || !o) {
        pn_free(b.p);
        cJSON_Delete(o);
        srv_error(r, 500, "out of memory");
        return;
    }
    cJSON_AddStringToObject(o, "command", b.p);
    cJSON_AddStringToObject(o, "result", result);
    if (note) cJSON_AddStringToObject(o, "note", note);
    srv_json(r, 200, o);
    cJSON_Delete(o);
    pn_free(b.p);
}

/* ---- exports ------------------------------------------------------------------------------- */

static void send_file(pn_server *s, const char *path, const char *type, const char *filename,
                      pn_serve_response *r) {
    unsigned char *data;
    size_t len;
    if (srv_read_file(path, (size_t)1 << 31, &data, &len) != PN_OK) {
        srv_error(r, 500, "%s", pn_last_error());
    } else {
        r->status = 200;
        r->type = type;
        r->body = data;
        r->len = len;
        r->filename = filename;
    }
    unlink(path);
}

static void export_mask(pn_server *s, srv_session *ss, const cJSON *o, pn_serve_response *r) {
    double *m, soft;
    if (!o) { srv_error(r, 400, "export/mask: the body must be {\"mask\": ..., \"soft\": W}"); return; }
    if (parse_mask(cJSON_GetObjectItemCaseSensitive(o, "mask"), ss->S.X.nf, &m, r)) return;
    if (!m) { srv_error(r, 400, "export/mask: no mask given"); return; }
    if (get_num(o, "soft", 0, 1e6, 0, &soft, r)) { pn_free(m); return; }
    if (soft > 0 && pn_mask_soften(&ss->S.X, m, soft, m) != PN_OK) {
        srv_error(r, 400, "soft mask: %s", pn_last_error());
        pn_free(m);
        return;
    }
    char path[1200];
    srv_temp_path(s, ".npy", path, sizeof path);
    pn_status st = pn_mask_write(path, m, ss->S.X.nf, 0);
    pn_free(m);
    if (st != PN_OK) { srv_error(r, 500, "%s", pn_last_error()); return; }
    send_file(s, path, "application/octet-stream", "mask.npy", r);
}

/* Fills from the dataset: {"part": NAME} (the subject's label file) or {"named": NAME}. */
static void fill(pn_server *s, srv_session *ss, const cJSON *o, pn_serve_response *r) {
    const cJSON *pv = o ? cJSON_GetObjectItemCaseSensitive(o, "part") : NULL;
    const cJSON *nv = o ? cJSON_GetObjectItemCaseSensitive(o, "named") : NULL;
    const char *part = cJSON_IsString(pv) ? pv->valuestring : NULL;
    const char *named = cJSON_IsString(nv) ? nv->valuestring : NULL;
    if (!part == !named) { srv_error(r, 400, "fill: give {\"part\": NAME} or {\"named\": NAME}"); return; }
    if (!s->have_data || ss->subject < 0) {
        srv_error(r, 400, "fill: the source is not a template of the dataset (no parts)");
        return;
    }
    const pn_mesh *X = &ss->S.X;
    double *m = pn_calloc((size_t)X->nf, sizeof *m);
    if (!m) { srv_error(r, 500, "out of memory"); return; }
    int file_error = 0;   /* the dataset names no such mask: 400; its file fails: 500 */
    if (pn_mask_from_dataset(&s->data, ss->subject, part ? part : named, part != NULL, X, m,
                             &file_error) != PN_OK) {
        srv_error(r, file_error ? 500 : 400, "fill: %s", pn_last_error());
    } else {
        cJSON *out = cJSON_CreateObject(), *faces = cJSON_AddArrayToObject(out, "faces");
        int n = 0;
        for (int t = 0; t < X->nf; t++)
            if (m[t] >= 0.5) { cJSON_AddItemToArray(faces, cJSON_CreateNumber(t)); n++; }
        cJSON_AddNumberToObject(out, "count", n);
        srv_json(r, 200, out);
        cJSON_Delete(out);
    }
    pn_free(m);
}

void srv_session_post(pn_server *s, srv_session *ss, const char *what, const cJSON *body,
                      pn_serve_response *r) {
    if (!strcmp(what, "fill")) { fill(s, ss, body, r); return; }
    if (!strcmp(what, "export/mask")) { export_mask(s, ss, body, r); return; }
    int ply = !strcmp(what, "export/ply"), obj = !strcmp(what, "export/obj");
    int dec = !strcmp(what, "decode"), cmd = !strcmp(what, "command");
    if (!ply && !obj && !dec && !cmd) { srv_error(r, 404, "not found"); return; }
    edit_req q;
    if (parse_req(ss, body, &q, r)) { req_free(&q); return; }
    if (cmd) {
        command_line(s, ss, &q, r);
        req_free(&q);
        return;
    }
    const int nv = ss->S.X.nv;
    double *V = pn_malloc_array((size_t)nv * 3, sizeof *V);
    if (!V) { srv_error(r, 500, "out of memory"); req_free(&q); return; }
    if (!decode(ss, &q, V, r)) {
        if (dec) {
            float *f = pn_malloc_array((size_t)nv * 3, sizeof *f);
            if (!f) srv_error(r, 500, "out of memory");
            else {
                for (long i = 0; i < 3L * nv; i++) f[i] = (float)V[i];
                r->status = 200;
                r->type = "application/octet-stream";
                r->body = (unsigned char *)f;
                r->len = (size_t)nv * 3 * sizeof *f;
                r->decode_ms = 1e3 * ss->S.e.t_decode;
            }
        } else {
            char path[1200];
            srv_temp_path(s, ply ? ".ply" : ".obj", path, sizeof path);
            /* the union of the masks colours a PLY, as the editing commands write it */
            double *u = NULL;
            if (ply && q.eff[0]) {
                u = pn_calloc((size_t)ss->S.X.nf, sizeof *u);
                for (int i = 0; u && i < q.n_layers; i++)
                    if (q.eff[i]) pn_mask_union(u, q.eff[i], ss->S.X.nf, u);
            }
            pn_status st;
            if (ply) st = pn_edit_session_write(&ss->S, V, u, path);
            else {
                pn_mesh out = ss->S.X;
                out.V = V;
                out.vcolor = NULL;
                st = pn_mesh_write(&out, path, NULL, NULL);
            }
            pn_free(u);
            if (st != PN_OK) srv_error(r, 500, "%s", pn_last_error());
            else send_file(s, path, ply ? "application/octet-stream" : "text/plain; charset=utf-8",
                           ply ? "edit.ply" : "edit.obj", r);
        }
    }
    pn_free(V);
    req_free(&q);
}
