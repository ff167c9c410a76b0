/* src/synth/skeleton.c — the hand and body skeletons (data tables), identities and kinematics.
 *
 * Identity: global scale s, thickness c, per-group factors len_f[g] = s(1 + σ_l u),
 * rad_f[g] = s c (1 + σ_r u), width w = s(1 + σ_w u), u uniform in [-1, 1].  Kinematics:
 * M_b = M_parent ∘ (p ↦ h_b + W_b (p - h_b)) with W_b = F_b Q_b F_bᵀ (see skeleton.h).
 * Shape legend: nb bones; A nb×9 (3×3 row-major per bone), t nb×3.
 * Units: metres.  Hand: wrist at the origin, fingers along +y, back of the hand +z, thumb at -x.
 * Body: feet near y = 0, facing +z, the subject's left at +x, arms in an A-pose.
 */
#include "synth/skeleton.h"
#include "core/vec3.h"

#include <math.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

/* ---- hand ------------------------------------------------------------------------------------ */

/* The tables are aligned by hand. */
// clang-format off

enum { H_PALM, H_THUMB1, H_THUMB2, H_THUMB3, H_INDEX1, H_INDEX2, H_INDEX3, H_MIDDLE1, H_MIDDLE2,
       H_MIDDLE3, H_RING1, H_RING2, H_RING3, H_PINKY1, H_PINKY2, H_PINKY3, H_NBONES };

static const char *const hand_parts[] = {"palm", "thumb", "index", "middle", "ring", "pinky"};

#define SEG(r0, r1) {PN_SYNTH_PRIM_BONE, {0, 0, 0}, {0, 0, 0}, r0, r1}
#define ELL(cx, cy, cz, ax, ay, az) {PN_SYNTH_PRIM_ELLIPSOID, {cx, cy, cz}, {ax, ay, az}, 0, 0}
/* A finger: three segments along dir; len groups g, radius group 2; ranges of a long finger. */
#define FINGER(nm, first, part, g, ox, oy, dx, dy, l1, l2, l3, ra, rb, rc, rd)                    \
    {nm "1", H_PALM, part, 0, {ox, oy, 0}, {dx, dy, 0}, l1, g, 2, 0, 1, {SEG(ra, rb)},            \
     {-15, 85}, {-12, 12}, {0, 0}},                                                               \
    {nm "2", first, part, 1, {0, 0, 0}, {dx, dy, 0}, l2, g, 2, 0, 1, {SEG(rb, rc)},              \
     {0, 100}, {0, 0}, {0, 0}},                                                                   \
    {nm "3", first + 1, part, 1, {0, 0, 0}, {dx, dy, 0}, l3, g, 2, 0, 1, {SEG(rc, rd)},          \
     {0, 75}, {0, 0}, {0, 0}}

static const pn_synth_bone_def hand_bones[H_NBONES] = {
    {"palm", -1, 0, 0, {0, 0, 0}, {0, 1, 0}, 0.082, 0, 0, 1, 6,
     {{PN_SYNTH_PRIM_CONE, {0, -0.070, 0}, {0, -0.004, 0}, 0.0225, 0.0235},       /* wrist stub */
      {PN_SYNTH_PRIM_CONE, {-0.018, 0.006, 0}, {-0.030, 0.080, 0}, 0.0125, 0.0110}, /* index mc */
      {PN_SYNTH_PRIM_CONE, {-0.006, 0.006, 0}, {-0.010, 0.082, 0}, 0.0125, 0.0115}, /* middle */
      {PN_SYNTH_PRIM_CONE, {0.006, 0.006, 0}, {0.010, 0.078, 0}, 0.0120, 0.0110},   /* ring */
      {PN_SYNTH_PRIM_CONE, {0.017, 0.006, 0}, {0.0285, 0.070, 0}, 0.0115, 0.0100},  /* pinky */
      ELL(-0.021, 0.028, -0.003, 0.015, 0.024, 0.011)},                            /* thenar pad */
     {0, 0}, {0, 0}, {0, 0}},
    {"thumb1", H_PALM, 1, 0, {-0.018, 0.010, -0.006}, {-0.72, 0.68, -0.16}, 0.042, 1, 1, 0, 1,
     {SEG(0.0120, 0.0100)}, {-10, 40}, {-25, 25}, {0, 0}},
    {"thumb2", H_THUMB1, 1, 1, {0, 0, 0}, {-0.72, 0.68, -0.16}, 0.032, 1, 1, 0, 1,
     {SEG(0.0095, 0.0088)}, {-10, 55}, {0, 0}, {0, 0}},
    {"thumb3", H_THUMB2, 1, 1, {0, 0, 0}, {-0.72, 0.68, -0.16}, 0.027, 1, 1, 0, 1,
     {SEG(0.0086, 0.0074)}, {-10, 75}, {0, 0}, {0, 0}},
    FINGER("index", H_INDEX1, 2, 2, -0.030, 0.080, -0.242, 0.970, 0.040, 0.025, 0.021,
           0.0082, 0.0076, 0.0071, 0.0063),
    FINGER("middle", H_MIDDLE1, 3, 3, -0.010, 0.082, -0.070, 0.998, 0.045, 0.028, 0.022,
           0.0084, 0.0078, 0.0073, 0.0065),
    FINGER("ring", H_RING1, 4, 4, 0.010, 0.078, 0.105, 0.995, 0.042, 0.026, 0.021,
           0.0079, 0.0074, 0.0069, 0.0062),
    FINGER("pinky", H_PINKY1, 5, 5, 0.0285, 0.070, 0.276, 0.961, 0.033, 0.020, 0.018,
           0.0073, 0.0068, 0.0063, 0.0057),
};

static const pn_synth_named_pose_def hand_named[] = {
    {"thumb-flex", 3, {{H_THUMB1, 30, 0, 0}, {H_THUMB2, 45, 0, 0}, {H_THUMB3, 60, 0, 0}}},
    {"index-flex", 3, {{H_INDEX1, 70, 0, 0}, {H_INDEX2, 80, 0, 0}, {H_INDEX3, 60, 0, 0}}},
    {"middle-flex", 3, {{H_MIDDLE1, 70, 0, 0}, {H_MIDDLE2, 80, 0, 0}, {H_MIDDLE3, 60, 0, 0}}},
    {"ring-flex", 3, {{H_RING1, 70, 0, 0}, {H_RING2, 80, 0, 0}, {H_RING3, 60, 0, 0}}},
    {"pinky-flex", 3, {{H_PINKY1, 70, 0, 0}, {H_PINKY2, 80, 0, 0}, {H_PINKY3, 60, 0, 0}}},
    {"index-spread", 1, {{H_INDEX1, 0, -12, 0}}},
};

static const pn_synth_skeleton hand_skeleton = {
    "hand", H_NBONES, hand_bones, 6, hand_parts,
    6, 3,
    {0.92, 1.08}, 0.06, 0.05, 0.04, 0.04,
    {0, 0, 1},
    0.0015, 0.0040,
    1, -0.030,
    0.8,
    (int)(sizeof hand_named / sizeof hand_named[0]), hand_named,
    1000, 0.0355, 1.3,
};

/* ---- body ------------------------------------------------------------------------------------ */

enum { B_PELVIS, B_SPINE, B_CHEST, B_NECK, B_HEAD, B_LARM1, B_LARM2, B_LARM3, B_RARM1, B_RARM2,
       B_RARM3, B_LLEG1, B_LLEG2, B_LLEG3, B_RLEG1, B_RLEG2, B_RLEG3, B_NBONES };

static const char *const body_parts[] = {"torso", "head", "larm", "rarm", "lleg", "rleg"};

/* s = +1 left, -1 right.  Arm abduction about +z raises the left arm for + and the right for -. */
#define ARM(nm, first, part, s, abdlo, abdhi)                                                     \
    {nm "1", B_CHEST, part, 0, {s * 0.170, 0.140, 0}, {s * 0.766, -0.643, 0}, 0.29, 1, 1, 0, 1,    \
     {SEG(0.048, 0.040)}, {-90, 40}, {abdlo, abdhi}, {-45, 45}},                                  \
    {nm "2", first, part, 1, {0, 0, 0}, {s * 0.766, -0.643, 0}, 0.26, 1, 1, 0, 1,                 \
     {SEG(0.038, 0.030)}, {-130, 0}, {0, 0}, {-60, 60}},                                          \
    {nm "3", first + 1, part, 1, {0, 0, 0}, {s * 0.766, -0.643, 0}, 0.18, 1, 1, 0, 1,             \
     {ELL(0, 0.085, 0, 0.026, 0.095, 0.045)}, {-60, 60}, {-20, 20}, {0, 0}}
#define LEG(nm, first, part, s, abdlo, abdhi)                                                     \
    {nm "1", B_PELVIS, part, 0, {s * 0.090, -0.030, 0}, {s * 0.04, -1, 0}, 0.43, 2, 2, 0, 1,      \
     {SEG(0.078, 0.052)}, {-110, 30}, {abdlo, abdhi}, {-30, 30}},                                 \
    {nm "2", first, part, 1, {0, 0, 0}, {s * 0.04, -1, 0}, 0.42, 2, 2, 0, 1,                      \
     {SEG(0.050, 0.036)}, {0, 130}, {0, 0}, {0, 0}},                                              \
    {nm "3", first + 1, part, 1, {0, 0, 0}, {0, -0.30, 0.95}, 0.20, 2, 2, 0, 1,                   \
     {SEG(0.040, 0.030)}, {-30, 40}, {0, 0}, {0, 0}}

static const pn_synth_bone_def body_bones[B_NBONES] = {
    {"pelvis", -1, 0, 0, {0, 0.95, 0}, {0, 1, 0}, 0.12, 0, 0, 1, 1,
     {ELL(0, 0.020, 0, 0.165, 0.120, 0.115)}, {0, 0}, {0, 0}, {0, 0}},
    {"spine", B_PELVIS, 0, 1, {0, 0, 0}, {0, 1, 0}, 0.20, 0, 0, 1, 1,
     {ELL(0, 0.090, 0, 0.145, 0.140, 0.100)}, {-25, 25}, {-15, 15}, {-25, 25}},
    {"chest", B_SPINE, 0, 1, {0, 0, 0}, {0, 1, 0}, 0.20, 0, 0, 1, 1,
     {ELL(0, 0.080, 0, 0.180, 0.140, 0.110)}, {-15, 15}, {-10, 10}, {-20, 20}},
    {"neck", B_CHEST, 1, 1, {0, 0, 0}, {0, 1, 0}, 0.09, 3, 3, 0, 1,
     {SEG(0.055, 0.050)}, {-30, 30}, {-25, 25}, {-50, 50}},
    {"head", B_NECK, 1, 1, {0, 0, 0}, {0, 1, 0}, 0.22, 3, 3, 0, 1,
     {ELL(0, 0.110, 0.010, 0.080, 0.115, 0.095)}, {-30, 30}, {-15, 15}, {-30, 30}},
    ARM("larm", B_LARM1, 2, 1, -30, 100),
    ARM("rarm", B_RARM1, 3, -1, -100, 30),
    LEG("lleg", B_LLEG1, 4, 1, -15, 45),
    LEG("rleg", B_RLEG1, 5, -1, -45, 15),
};

static const pn_synth_named_pose_def body_named[] = {
    {"larm-raise", 1, {{B_LARM1, 0, 80, 0}}},
    {"rarm-raise", 1, {{B_RARM1, 0, -80, 0}}},
    {"lelbow-bend", 1, {{B_LARM2, -90, 0, 0}}},
    {"relbow-bend", 1, {{B_RARM2, -90, 0, 0}}},
    {"lknee-lift", 2, {{B_LLEG1, -80, 0, 0}, {B_LLEG2, 90, 0, 0}}},
    {"rknee-lift", 2, {{B_RLEG1, -80, 0, 0}, {B_RLEG2, 90, 0, 0}}},
    {"head-turn", 2, {{B_NECK, 0, 0, 35}, {B_HEAD, 0, 0, 20}}},
};

static const pn_synth_skeleton body_skeleton = {
    "body", B_NBONES, body_bones, 6, body_parts,
    4, 4,
    {0.90, 1.10}, 0.05, 0.08, 0.07, 0.08,
    {0, 0, 1},
    0.015, 0.030,
    0, 0.0,
    0.6,
    (int)(sizeof body_named / sizeof body_named[0]), body_named,
    2000, 1.72, 1.25,
};

// clang-format on

const pn_synth_skeleton *pn_synth_skeleton_get(pn_synth_kind kind) {
    return kind == PN_SYNTH_BODY ? &body_skeleton : &hand_skeleton;
}

int pn_synth_bone_index(const pn_synth_skeleton *skel, const char *name) {
    for (int b = 0; b < skel->nbones; b++)
        if (!strcmp(skel->bones[b].name, name)) return b;
    return -1;
}

int pn_synth_part_index(const pn_synth_skeleton *skel, const char *name) {
    for (int i = 0; i < skel->nparts; i++)
        if (!strcmp(skel->parts[i], name)) return i;
    return -1;
}

/* ---- identities ------------------------------------------------------------------------------ */

/* F (row-major, columns x y z) from direction d and reference up. */
static void make_frame(double *F, const double *dir, const double *up) {
    double y[3] = {dir[0], dir[1], dir[2]};
    double ny = pn_vec3_normalize(y);
    PN_ASSERT(ny > 0);
    (void)ny;
    double u = up[0] * y[0] + up[1] * y[1] + up[2] * y[2];
    double z[3] = {up[0] - u * y[0], up[1] - u * y[1], up[2] - u * y[2]};
    double nz = pn_vec3_normalize(z);
    PN_ASSERT(nz > 0);
    (void)nz;
    double x[3];
    pn_vec3_cross(y, z, x);
    for (int r = 0; r < 3; r++) {
        F[r * 3 + 0] = x[r];
        F[r * 3 + 1] = y[r];
        F[r * 3 + 2] = z[r];
    }
}

static void frame_apply(double *out, const double *F, const double *o, const double *local) {
    for (int r = 0; r < 3; r++)
        out[r] = o[r] + F[r * 3] * local[0] + F[r * 3 + 1] * local[1] + F[r * 3 + 2] * local[2];
}

void pn_synth_identity_make(pn_synth_identity *id, const pn_synth_skeleton *skel, uint64_t seed,
                            int index) {
    PN_ASSERT(skel->nbones <= PN_SYNTH_MAX_BONES);
    PN_ASSERT(skel->n_len_groups <= PN_SYNTH_MAX_GROUPS &&
              skel->n_rad_groups <= PN_SYNTH_MAX_GROUPS);
    memset(id, 0, sizeof *id);
    id->skel = skel;
    id->nb = skel->nbones;
    double s = 1, thick = 1;
    id->width_f = 1;
    for (int g = 0; g < PN_SYNTH_MAX_GROUPS; g++) id->len_f[g] = id->rad_f[g] = 1;
    if (index >= 0) {
        uint64_t key[2] = {seed, (uint64_t)index};
        uint64_t h = pn_hash64(PN_HASH_INIT, skel->name, strlen(skel->name));
        pn_rng r;
        pn_rng_init(&r, pn_hash64(h, key, sizeof key));
        s = pn_rng_range(&r, skel->scale_range[0], skel->scale_range[1]);
        thick = 1 + skel->thick_sigma * pn_rng_range(&r, -1, 1);
        id->width_f = s * (1 + skel->width_sigma * pn_rng_range(&r, -1, 1));
        for (int g = 0; g < skel->n_len_groups; g++)
            id->len_f[g] = s * (1 + skel->len_sigma * pn_rng_range(&r, -1, 1));
        for (int g = 0; g < skel->n_rad_groups; g++)
            id->rad_f[g] = s * thick * (1 + skel->rad_sigma * pn_rng_range(&r, -1, 1));
    }
    id->scale = s;
    for (int b = 0; b < skel->nbones; b++) {
        const pn_synth_bone_def *d = &skel->bones[b];
        PN_ASSERT(d->parent < b && (b == 0) == (d->parent < 0));
        make_frame(id->frame[b], d->dir, skel->up);
        id->length[b] = d->length * id->len_f[d->len_group];
        if (d->parent < 0) {
            memcpy(id->head[b], d->offset, sizeof id->head[b]);
        } else if (d->at_tail) {
            memcpy(id->head[b], id->tail[d->parent], sizeof id->head[b]);
        } else {
            const pn_synth_bone_def *pd = &skel->bones[d->parent];
            double rf = id->rad_f[pd->rad_group];
            double o[3] = {d->offset[0] * (pd->wide ? id->width_f : rf),
                           d->offset[1] * id->len_f[pd->len_group], d->offset[2] * rf};
            frame_apply(id->head[b], id->frame[d->parent], id->head[d->parent], o);
        }
        double along[3] = {0, id->length[b], 0};
        frame_apply(id->tail[b], id->frame[b], id->head[b], along);
        double rf = id->rad_f[d->rad_group], lf = id->len_f[d->len_group];
        double sc[3] = {d->wide ? id->width_f : rf, lf, rf};
        for (int k = 0; k < d->nprim; k++) {
            const pn_synth_prim_def *pd = &d->prim[k];
            PN_ASSERT(id->np < PN_SYNTH_MAX_PRIMS);
            pn_synth_prim *p = &id->prim[id->np++];
            p->bone = b;
            p->r0 = pd->r0 * rf;
            p->r1 = pd->r1 * rf;
            if (pd->kind == PN_SYNTH_PRIM_BONE) {
                p->kind = PN_SYNTH_PRIM_CONE;
                memcpy(p->a, id->head[b], sizeof p->a);
                memcpy(p->b, id->tail[b], sizeof p->b);
            } else if (pd->kind == PN_SYNTH_PRIM_CONE) {
                p->kind = PN_SYNTH_PRIM_CONE;
                double l0[3] = {pd->p0[0] * sc[0], pd->p0[1] * sc[1], pd->p0[2] * sc[2]};
                double l1[3] = {pd->p1[0] * sc[0], pd->p1[1] * sc[1], pd->p1[2] * sc[2]};
                frame_apply(p->a, id->frame[b], id->head[b], l0);
                frame_apply(p->b, id->frame[b], id->head[b], l1);
            } else {
                p->kind = PN_SYNTH_PRIM_ELLIPSOID;
                double l0[3] = {pd->p0[0] * sc[0], pd->p0[1] * sc[1], pd->p0[2] * sc[2]};
                frame_apply(p->a, id->frame[b], id->head[b], l0);
                for (int i = 0; i < 3; i++) {
                    p->ax[i] = pd->p1[i] * sc[i];
                    for (int j = 0; j < 3; j++) p->R[i * 3 + j] = id->frame[b][j * 3 + i];
                }
            }
            if (p->kind == PN_SYNTH_PRIM_CONE) {
                double l2 = 0;
                for (int i = 0; i < 3; i++) {
                    p->c[i] = 0.5 * (p->a[i] + p->b[i]);
                    l2 += (p->b[i] - p->a[i]) * (p->b[i] - p->a[i]);
                }
                p->rad = 0.5 * sqrt(l2) + fmax(p->r0, p->r1);
            } else {
                memcpy(p->c, p->a, sizeof p->c);
                p->rad = fmax(p->ax[0], fmax(p->ax[1], p->ax[2]));
            }
        }
    }
    id->cut_y = skel->cut_y * id->len_f[skel->bones[0].len_group];
}

/* ---- poses ----------------------------------------------------------------------------------- */

void pn_synth_pose_rest(pn_synth_pose *p) { memset(p, 0, sizeof *p); }

void pn_synth_pose_random(pn_synth_pose *p, const pn_synth_skeleton *skel, pn_rng *r) {
    pn_synth_pose_rest(p);
    double f = skel->random_fraction;
    for (int b = 0; b < skel->nbones; b++) {
        const pn_synth_bone_def *d = &skel->bones[b];
        const double *rg[3] = {d->flex, d->abd, d->twist};
        for (int k = 0; k < 3; k++)
            p->angles[b * 3 + k] = pn_rng_range(r, f * rg[k][0], f * rg[k][1]) * DEG;
    }
}

void pn_synth_pose_named(pn_synth_pose *p, const pn_synth_skeleton *skel, int i) {
    PN_ASSERT(i >= 0 && i < skel->n_named);
    pn_synth_pose_rest(p);
    const pn_synth_named_pose_def *n = &skel->named[i];
    for (int k = 0; k < n->nset; k++) {
        int b = n->set[k].bone;
        p->angles[b * 3 + 0] = n->set[k].flex * DEG;
        p->angles[b * 3 + 1] = n->set[k].abd * DEG;
        p->angles[b * 3 + 2] = n->set[k].twist * DEG;
    }
}

void pn_synth_pose_lerp(pn_synth_pose *p, const pn_synth_pose *a, const pn_synth_pose *b,
                        double t) {
    for (int i = 0; i < PN_SYNTH_MAX_BONES * 3; i++)
        p->angles[i] = (1 - t) * a->angles[i] + t * b->angles[i];
}

static void matmul3(double *C, const double *A, const double *B) {
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[i * 3 + j] = A[i * 3] * B[j] + A[i * 3 + 1] * B[3 + j] + A[i * 3 + 2] * B[6 + j];
    memcpy(C, T, sizeof T);
}

void pn_synth_bone_transforms(double *A, double *t, const pn_synth_identity *id,
                              const pn_synth_pose *p) {
    for (int b = 0; b < id->nb; b++) {
        double fl = -p->angles[b * 3], ab = p->angles[b * 3 + 1], tw = p->angles[b * 3 + 2];
        double cz = cos(ab), sz = sin(ab), cx = cos(fl), sx = sin(fl), cy = cos(tw), sy = sin(tw);
        double Rz[9] = {cz, -sz, 0, sz, cz, 0, 0, 0, 1};
        double Rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx};
        double Ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
        double Q[9], W[9], Ft[9];
        matmul3(Q, Rz, Rx);
        matmul3(Q, Q, Ry);
        const double *F = id->frame[b];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) Ft[i * 3 + j] = F[j * 3 + i];
        matmul3(W, F, Q);
        matmul3(W, W, Ft); /* W = F Q Fᵀ */
        const double *h = id->head[b];
        double c[3]; /* c = h - W h */
        for (int i = 0; i < 3; i++)
            c[i] = h[i] - (W[i * 3] * h[0] + W[i * 3 + 1] * h[1] + W[i * 3 + 2] * h[2]);
        if (fl == 0 && ab == 0 && tw == 0) { /* a joint at rest is exactly I */
            static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
            memcpy(W, I, sizeof W);
            c[0] = c[1] = c[2] = 0;
        }
        int par = id->skel->bones[b].parent;
        double *Ab = A + b * 9, *tb = t + b * 3;
        if (par < 0) {
            memcpy(Ab, W, sizeof W);
            memcpy(tb, c, sizeof c);
        } else {
            const double *Ap = A + par * 9, *tp = t + par * 3;
            matmul3(Ab, Ap, W);         /* A_b = A_p W */
            for (int i = 0; i < 3; i++) /* t_b = A_p c + t_p */
                tb[i] = Ap[i * 3] * c[0] + Ap[i * 3 + 1] * c[1] + Ap[i * 3 + 2] * c[2] + tp[i];
        }
    }
}
