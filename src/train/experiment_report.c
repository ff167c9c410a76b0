/* src/train/experiment_report.c — the experiment's report tables: report.md (the paper's tables,
 * the ablation) and report.json (every metric of every run) (experiment_impl.h).
 */
#include "train/experiment_impl.h"
#include "core/fileio.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* report.json's key of each metric (M_*) */
static const char *metric_key[M_N] = {
    "recon_mse", "recon_chamfer", "recon_hausdorff", "recon_pose_sd", "interp_mse",
    "interp_chamfer", "partial_mse_inside", "partial_mse_outside", "partial_edge",
    "partial_area", "partial_normal_deg", "steps", "train_seconds", "recon_mse_placed",
    "interp_mse_placed"};

/* mean and sample standard deviation of metric k over a method's runs (NaN-free runs only) */
static void stat_of(const method *m, int k, double *mean, double *sd, int *n) {
    double s = 0, q = 0;
    int c = 0;
    for (int i = 0; i < m->n_runs; i++) {
        double x = m->runs[i].m[k];
        if (!isfinite(x)) continue;
        s += x; q += x * x; c++;
    }
    *n = c;
    *mean = c ? s / c : NAN;
    double v = c > 1 ? (q - s * s / c) / (c - 1) : NAN;
    *sd = c > 1 ? sqrt(v > 0 ? v : 0) : NAN;
}

static void fmt_stat(char *buf, size_t n, const method *m, int k, const char *f) {
    double mean, sd;
    int c;
    stat_of(m, k, &mean, &sd, &c);
    char a[40], b[40];
    if (!c) { snprintf(buf, n, "—"); return; }
    snprintf(a, sizeof a, f, mean);
    if (c > 1) { snprintf(b, sizeof b, f, sd); snprintf(buf, n, "%s ± %s", a, b); }
    else snprintf(buf, n, "%s", a);
}

static double mean_of(const method *m, int k) {
    double mean, sd;
    int c;
    stat_of(m, k, &mean, &sd, &c);
    return mean;
}

static const char *ratio(char *buf, size_t n, double a, double b) {
    double r = a / b;
    if (isfinite(r)) snprintf(buf, n, "%.3f", r);
    else snprintf(buf, n, "—");
    return buf;
}

static void machine(int *nproc, char *cpu, size_t n) {
    *nproc = (int)sysconf(_SC_NPROCESSORS_ONLN);
    snprintf(cpu, n, "unknown");
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f) return;
    char line[512];
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "model name", 10)) {
            char *c = strchr(line, ':');
            if (c) {
                c++;
                while (*c == ' ') c++;
                c[strcspn(c, "\n")] = 0;
                snprintf(cpu, n, "%s", c);
            }
            break;
        }
    fclose(f);
}

pn_status pn_exp_write_report_md(const pn_experiment_options *o, const items *it,
                                 const method *ms, int nm, double lr, const char *path) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    FILE *f = a.f;
    int nproc;
    char rb[32], cpu[256], c1[160], c2[160], c3[160], c4[160], c5[160];
    machine(&nproc, cpu, sizeof cpu);
    time_t now = time(NULL);
    char date[64];
    strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", gmtime(&now));
    pn_model_config b = pn_exp_base_config(o);
    fprintf(f, "# Experiment report\n\n");
    fprintf(f, "- data: `%s`; train subjects: %s; test subjects: %s\n", o->data_dir,
            o->train_ids ? o->train_ids : "(dataset splits)", o->test_ids ? o->test_ids : "(dataset splits)");
    fprintf(f, "- budget per configuration and seed: ");
    if (o->steps) fprintf(f, "%ld steps", o->steps);
    if (o->steps && o->budget > 0) fprintf(f, " or ");
    if (o->budget > 0) fprintf(f, "%.0f s", o->budget);
    fprintf(f, " (whichever first), batch %d, lr %g, Adam; seeds: %d\n", o->batch, lr, o->seeds);
    fprintf(f, "- model size: %s (width %d, %d blocks, K %d, latent %d, decoder %d x %d, dropout %g)\n",
            o->small ? "small" : "paper", b.width, b.n_block, b.k_eig, b.latent, b.dec_width,
            b.dec_layers, b.dropout);
    fprintf(f, "- machine: %d CPUs, %s; commit %s; %s\n", nproc, cpu, o->commit ? o->commit : "unknown",
            date);
    fprintf(f, "- test items: %d reconstruction targets, %d sequences (%d frames), %d partial poses\n",
            it->n_rec, it->n_seq, it->n_frames, it->n_part);
    fprintf(f, "- every error in squared mesh units (m² for the MakeHuman sets) unless marked; "
               "definitions in docs/metrics.md; values: mean ± sample sd over seeds\n\n");

    fprintf(f, "## Table 1 — reconstruction of the test poses\n\n");
    fprintf(f, "| method | MSE per vertex | × identity | placed MSE | Chamfer | Hausdorff (m) | pose sd of MSE | steps | train s |\n");
    fprintf(f, "|---|---|---|---|---|---|---|---|---|\n");
    double id_rec = mean_of(&ms[0], M_REC_MSE), id_int = mean_of(&ms[0], M_INT_MSE);
    double id_part = mean_of(&ms[0], M_PART_IN);
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_LINEAR || ms[i].kind == METH_ARAP) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_REC_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_REC_CD, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_REC_HD, "%.4f");
        fmt_stat(c4, sizeof c4, &ms[i], M_REC_SD, "%.2e");
        fmt_stat(c5, sizeof c5, &ms[i], M_STEPS, "%.0f");
        char c6[160], c7[160];
        fmt_stat(c6, sizeof c6, &ms[i], M_SECONDS, "%.0f");
        fmt_stat(c7, sizeof c7, &ms[i], M_REC_PLACED, "%.3e");
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_REC_MSE), id_rec), c7, c2, c3, c4, c5, c6);
    }
    fprintf(f, "\n## Tables 2–3 — interpolation against the ground-truth frames\n\n");
    fprintf(f, "Latent interpolation from the first frame (the template: code 0, or a pose: its "
               "code) to the last frame, decoded at each frame's t (%s decoding); linear = "
               "(1 - t) first + t last; errors (centred shapes; placed: not centred, the output "
               "where the command puts it) averaged over the intermediate "
               "frames (strictly between the first and the last) of every sequence.\n\n",
            o->residual ? "residual: X + D(f, Z) - D(f, 0)" : "plain: D(f, Z), the paper's");
    fprintf(f, "| method | MSE per vertex | × identity | placed MSE | Chamfer |");
    for (int q = 0; q < it->n_seq; q++) fprintf(f, " %s |", it->seq[q].name);
    fprintf(f, "\n|---|---|---|---|---|");
    for (int q = 0; q < it->n_seq; q++) fprintf(f, "---|");
    fprintf(f, "\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_INT_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_INT_CD, "%.3e");
        fmt_stat(c4, sizeof c4, &ms[i], M_INT_PLACED, "%.3e");
        fprintf(f, "| %s | %s | %s | %s | %s |", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_INT_MSE), id_int), c4, c2);
        for (int q = 0; q < it->n_seq; q++) {
            double s_ = 0;
            int c = 0;
            for (int k = 0; k < ms[i].n_runs; k++)
                if (isfinite(ms[i].runs[k].seq_mse[q])) { s_ += ms[i].runs[k].seq_mse[q]; c++; }
            fprintf(f, " %s |", c ? (snprintf(c3, sizeof c3, "%.2e", s_ / c), c3) : "—");
        }
        fprintf(f, "\n");
    }
    fprintf(f, "\n## Partial deformation against ground truth\n\n");
    fprintf(f, "partial(X → full pose, part mask) (%s decoding, %s frame, anchored on the unmasked region) "
               "against the pose with only that part's joints rotated; MSE inside / outside the mask (vertices of masked faces / the others, not "
               "centred); distortion on the masked faces against the true pose: mean |edge-length "
               "ratio − 1|, mean |area ratio − 1|, mean normal-angle change (degrees).\n\n",
            o->residual ? "residual" : "plain",
            o->parent_frame ? "parent (docs/model.md)" : "world (the paper's)");
    fprintf(f, "| method | MSE inside | × identity | MSE outside | edge ratio err | area ratio err | normal angle (°) |\n");
    fprintf(f, "|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_LINEAR) continue;
        char c6[160];
        fmt_stat(c1, sizeof c1, &ms[i], M_PART_IN, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_PART_OUT, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_PART_EDGE, "%.4f");
        fmt_stat(c4, sizeof c4, &ms[i], M_PART_AREA, "%.4f");
        fmt_stat(c6, sizeof c6, &ms[i], M_PART_NORMAL, "%.2f");
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s |\n", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_PART_IN), id_part), c2, c3, c4, c6);
    }
    fprintf(f, "\n## Ablation (same budget and seeds for every row)\n\n");
    fprintf(f, "| configuration | what | `pandas train` option | recon MSE | interp MSE | partial MSE inside |\n");
    fprintf(f, "|---|---|---|---|---|---|\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind != METH_MODEL) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_REC_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_INT_MSE, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_PART_IN, "%.3e");
        fprintf(f, "| %s | %s | `%s` | %s | %s | %s |\n", ms[i].name, ms[i].what,
                *ms[i].option ? ms[i].option : "(defaults)", c1, c2, c3);
    }
    fprintf(f, "\nSteps cost differently per configuration (the DiffusionNet decoder about 1.7x "
               "ours): with --steps every row has the same number of updates, with --budget the "
               "same seconds.\n");
    if (o->figures)
        fprintf(f, "\nFigures: `figures/interp_error.png` (MSE per frame), "
                   "`figures/interp_heatmap.png` (a middle frame, per-vertex error), "
                   "`figures/partial_heatmap.png` (the first partial pose, per-vertex error).\n");
    return pn_atomic_commit(&a);
}

static cJSON *json_array(const double *x, int n) {
    cJSON *a = cJSON_CreateArray();
    for (int i = 0; a && i < n; i++)
        cJSON_AddItemToArray(a, isfinite(x[i]) ? cJSON_CreateNumber(x[i]) : cJSON_CreateNull());
    return a;
}

pn_status pn_exp_write_report_json(const pn_experiment_options *o, const items *it,
                                   const method *ms, int nm, double lr, const char *path) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return PN_ERR_NOMEM;
    int nproc;
    char cpu[256];
    machine(&nproc, cpu, sizeof cpu);
    cJSON_AddStringToObject(root, "data", o->data_dir);
    cJSON_AddStringToObject(root, "train", o->train_ids ? o->train_ids : "");
    cJSON_AddStringToObject(root, "test", o->test_ids ? o->test_ids : "");
    cJSON_AddNumberToObject(root, "steps", (double)o->steps);
    cJSON_AddNumberToObject(root, "budget_seconds", o->budget);
    cJSON_AddNumberToObject(root, "seeds", o->seeds);
    cJSON_AddNumberToObject(root, "lr", lr);
    cJSON_AddNumberToObject(root, "batch", o->batch);
    cJSON_AddStringToObject(root, "model_size", o->small ? "small" : "paper");
    cJSON_AddStringToObject(root, "decoding", o->residual ? "residual" : "plain");
    cJSON_AddStringToObject(root, "partial_frame", o->parent_frame ? "parent" : "world");
    cJSON_AddNumberToObject(root, "nproc", nproc);
    cJSON_AddStringToObject(root, "cpu", cpu);
    cJSON_AddStringToObject(root, "commit", o->commit ? o->commit : "unknown");
    cJSON *seqs = cJSON_AddArrayToObject(root, "sequences");
    for (int q = 0; q < it->n_seq; q++) {
        cJSON *s = cJSON_CreateObject();
        cJSON_AddStringToObject(s, "name", it->seq[q].name);
        cJSON_AddItemToObject(s, "t", json_array(it->seq[q].t, it->seq[q].n));
        cJSON_AddItemToArray(seqs, s);
    }
    cJSON *parts = cJSON_AddArrayToObject(root, "partials");
    for (int q = 0; q < it->n_part; q++) {
        cJSON *p = cJSON_CreateObject();
        cJSON_AddStringToObject(p, "target", it->part[q].name);
        cJSON_AddStringToObject(p, "full", it->part[q].full);
        cJSON_AddStringToObject(p, "mask", it->part[q].mask);
        cJSON_AddItemToArray(parts, p);
    }
    cJSON_AddNumberToObject(root, "recon_targets", it->n_rec);
    cJSON *rp = cJSON_AddArrayToObject(root, "recon_poses");
    for (int q = 0; rp && q < it->n_rec; q++) cJSON_AddItemToArray(rp, cJSON_CreateString(it->rec[q].name));
    cJSON *meths = cJSON_AddArrayToObject(root, "methods");
    for (int i = 0; i < nm; i++) {
        cJSON *m = cJSON_CreateObject();
        cJSON_AddStringToObject(m, "name", ms[i].name);
        cJSON_AddStringToObject(m, "what", ms[i].what);
        cJSON_AddStringToObject(m, "option", ms[i].option);
        cJSON *mean = cJSON_AddObjectToObject(m, "mean"), *sd = cJSON_AddObjectToObject(m, "sd");
        for (int k = 0; k < M_N; k++) {
            double a, b;
            int c;
            stat_of(&ms[i], k, &a, &b, &c);
            cJSON_AddItemToObject(mean, metric_key[k], isfinite(a) ? cJSON_CreateNumber(a) : cJSON_CreateNull());
            cJSON_AddItemToObject(sd, metric_key[k], isfinite(b) ? cJSON_CreateNumber(b) : cJSON_CreateNull());
        }
        cJSON *runs = cJSON_AddArrayToObject(m, "runs");
        for (int r = 0; r < ms[i].n_runs; r++) {
            const result *x = &ms[i].runs[r];
            cJSON *o2 = cJSON_CreateObject();
            for (int k = 0; k < M_N; k++)
                cJSON_AddItemToObject(o2, metric_key[k], isfinite(x->m[k]) ? cJSON_CreateNumber(x->m[k]) : cJSON_CreateNull());
            cJSON_AddItemToObject(o2, "frame_mse", json_array(x->frame_mse, it->n_frames));
            cJSON_AddItemToObject(o2, "frame_chamfer", json_array(x->frame_cd, it->n_frames));
            cJSON_AddItemToObject(o2, "sequence_mse", json_array(x->seq_mse, it->n_seq));
            cJSON_AddItemToObject(o2, "partial_mse_inside", json_array(x->part_in, it->n_part));
            cJSON_AddItemToObject(o2, "recon_pose_mse", json_array(x->rec_mse, it->n_rec));
            cJSON_AddItemToArray(runs, o2);
        }
        cJSON_AddItemToArray(meths, m);
    }
    char *txt = cJSON_Print(root);
    cJSON_Delete(root);
    if (!txt) return PN_ERR_NOMEM;
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s == PN_OK) {
        fputs(txt, a.f);
        fputc('\n', a.f);
        s = pn_atomic_commit(&a);
    }
    cJSON_free(txt);
    return s;
}
