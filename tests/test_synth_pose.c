/* tests/test_synth_pose.c — kinematics (rest = identity exactly, rigid bone maps, joints stay
 * connected, an analytic 90° flex), skinning weights (partition of unity, rest pose exact),
 * labels, pose interpolation endpoints, and locality of the named single-part poses: measured,
 * every moved vertex touches the posed part or a part adjacent to it, and parts not adjacent do
 * not move at all.
 */
#include "test_util.h"
#include "mesh/mesh.h"
#include "synth/field.h"
#include "synth/synth.h"

#include <math.h>
#include <string.h>

PN_TEST(synth, kinematics) {
    const pn_synth_skeleton *s = pn_synth_skeleton_get(PN_SYNTH_HAND);
    pn_synth_identity id;
    pn_synth_identity_make(&id, s, 3, 1);
    double A[PN_SYNTH_MAX_BONES * 9], tr[PN_SYNTH_MAX_BONES * 3];
    pn_synth_pose p;
    pn_synth_pose_rest(&p);
    pn_synth_bone_transforms(A, tr, &id, &p);
    int exact = 1;
    for (int b = 0; b < id.nb; b++)
        for (int i = 0; i < 9; i++)
            exact &= A[9 * b + i] == (i % 4 == 0) && (i >= 3 || tr[3 * b + i] == 0);
    CHECK(t, exact, "rest pose maps are exactly the identity");
    for (int k = 0; k < 2; k++) {
        const pn_synth_skeleton *sk = pn_synth_skeleton_get((pn_synth_kind)k);
        pn_synth_identity_make(&id, sk, 3, 1);
        pn_rng r;
        pn_rng_init(&r, 5);
        pn_synth_pose_random(&p, sk, &r);
        pn_synth_bone_transforms(A, tr, &id, &p);
        double worst_orth = 0, worst_joint = 0, worst_det = 0;
        for (int b = 0; b < id.nb; b++) {
            const double *M = &A[9 * b];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) {
                    double d = M[i] * M[j] + M[3 + i] * M[3 + j] + M[6 + i] * M[6 + j] - (i == j);
                    worst_orth = fmax(worst_orth, fabs(d));
                }
            double det = M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
                         M[2] * (M[3] * M[7] - M[4] * M[6]);
            worst_det = fmax(worst_det, fabs(det - 1));
            int par = sk->bones[b].parent;
            if (par < 0) continue;
            const double *h = id.head[b], *P = &A[9 * par];
            for (int i = 0; i < 3; i++) { /* the joint is where both bones put it */
                double yb =
                    M[3 * i] * h[0] + M[3 * i + 1] * h[1] + M[3 * i + 2] * h[2] + tr[3 * b + i];
                double yp =
                    P[3 * i] * h[0] + P[3 * i + 1] * h[1] + P[3 * i + 2] * h[2] + tr[3 * par + i];
                worst_joint = fmax(worst_joint, fabs(yb - yp));
            }
        }
        CHECK(t, worst_orth < 1e-12 && worst_det < 1e-12, "%s: bone maps not rotations (%g, %g)",
              sk->name, worst_orth, worst_det);
        CHECK(t, worst_joint < 1e-12, "%s: joints separate by %g", sk->name, worst_joint);
    }
    /* analytic: flexing index1 by 90° turns it to -z of its frame (towards the palm) */
    pn_synth_identity_make(&id, s, 0, -1);
    int b = pn_synth_bone_index(s, "index1");
    pn_synth_pose_rest(&p);
    p.angles[3 * b] = M_PI / 2;
    pn_synth_bone_transforms(A, tr, &id, &p);
    double got[3], want[3];
    for (int i = 0; i < 3; i++) {
        double yt = tr[3 * b + i], yh = tr[3 * b + i];
        for (int j = 0; j < 3; j++) {
            yt += A[9 * b + 3 * i + j] * id.tail[b][j];
            yh += A[9 * b + 3 * i + j] * id.head[b][j];
        }
        got[i] = yt - yh;
        want[i] = -id.length[b] * id.frame[b][3 * i + 2];
    }
    check_close(t, "index1 flexed 90 deg", got, want, 3, 0, 1e-15);
    CHECK(t, id.frame[b][8] > 0.99, "the hand frame's z is the back of the hand (+z)");
}

PN_TEST(synth, pose_lerp_endpoints) {
    const pn_synth_skeleton *s = pn_synth_skeleton_get(PN_SYNTH_BODY);
    pn_rng r;
    pn_rng_init(&r, 11);
    pn_synth_pose a, b, p;
    pn_synth_pose_random(&a, s, &r);
    pn_synth_pose_random(&b, s, &r);
    pn_synth_pose_lerp(&p, &a, &b, 0.0);
    CHECK(t, !memcmp(&p, &a, sizeof p), "t = 0 gives the first pose exactly");
    pn_synth_pose_lerp(&p, &a, &b, 1.0);
    CHECK(t, !memcmp(&p, &b, sizeof p), "t = 1 gives the second pose exactly");
    pn_synth_pose_lerp(&p, &a, &b, 0.25);
    double got = p.angles[3 * 5 + 1],
           want = 0.75 * a.angles[3 * 5 + 1] + 0.25 * b.angles[3 * 5 + 1];
    check_close(t, "t = 0.25", &got, &want, 1, 1e-15, 0);
    /* random angles stay in the shrunk ranges */
    int inside = 1;
    for (int k = 0; k < s->nbones; k++) {
        const pn_synth_bone_def *d = &s->bones[k];
        const double *rg[3] = {d->flex, d->abd, d->twist};
        for (int j = 0; j < 3; j++) {
            double v = a.angles[3 * k + j] * 180 / M_PI, f = s->random_fraction;
            inside &= v >= f * rg[j][0] - 1e-9 && v <= f * rg[j][1] + 1e-9;
        }
    }
    CHECK(t, inside, "random angles within their ranges");
}

typedef struct posed_set {
    pn_synth_identity id;
    pn_mesh m;
    pn_synth_skin sk;
} posed_set;

static int setup(pn_test_ctx *t, posed_set *ps, pn_synth_kind kind, int nv) {
    pn_synth_identity_make(&ps->id, pn_synth_skeleton_get(kind), 1, 0);
    CHECK_OK(t, pn_synth_surface(&ps->m, &ps->id, nv, 0, NULL));
    if (!ps->m.nv) return 0;
    CHECK_OK(t, pn_synth_skin_init(&ps->sk, &ps->m, &ps->id));
    return ps->sk.W != NULL;
}

PN_TEST(synth, skin_weights_labels) {
    posed_set ps;
    if (!setup(t, &ps, PN_SYNTH_HAND, 800)) {
        pn_mesh_free(&ps.m);
        return;
    }
    const pn_synth_skeleton *s = ps.id.skel;
    double worst = 0, wmin = 0;
    for (int v = 0; v < ps.m.nv; v++) {
        double sum = 0;
        for (int b = 0; b < ps.sk.nb; b++) {
            sum += ps.sk.W[v * ps.sk.nb + b];
            wmin = fmin(wmin, ps.sk.W[v * ps.sk.nb + b]);
        }
        worst = fmax(worst, fabs(sum - 1));
    }
    CHECK(t, worst < 1e-12 && wmin >= 0, "weights: |sum - 1| <= %g, min %g", worst, wmin);
    double *V = pn_malloc_array((size_t)ps.m.nv * 3, sizeof(double));
    pn_synth_pose p;
    pn_synth_pose_rest(&p);
    pn_synth_skin_apply(V, &ps.sk, &ps.m, &ps.id, &p);
    CHECK(t, !memcmp(V, ps.m.V, (size_t)ps.m.nv * 3 * sizeof(double)),
          "rest pose reproduces the rest mesh exactly");
    int count[PN_SYNTH_MAX_PARTS] = {0};
    for (int f = 0; f < ps.m.nf; f++) count[ps.sk.label[f]]++;
    for (int k = 0; k < s->nparts; k++)
        CHECK(t, count[k] > 10, "part %s has %d faces", s->parts[k], count[k]);
    /* the face nearest each fingertip carries that finger's label */
    const char *tips[5] = {"thumb3", "index3", "middle3", "ring3", "pinky3"};
    for (int k = 0; k < 5; k++) {
        int b = pn_synth_bone_index(s, tips[k]), best = -1;
        double bd = HUGE_VAL;
        for (int f = 0; f < ps.m.nf; f++) {
            double d = 0;
            for (int i = 0; i < 3; i++) {
                double c = (ps.m.V[3 * ps.m.F[3 * f] + i] + ps.m.V[3 * ps.m.F[3 * f + 1] + i] +
                            ps.m.V[3 * ps.m.F[3 * f + 2] + i]) /
                               3 -
                           ps.id.tail[b][i];
                d += c * c;
            }
            if (d < bd) {
                bd = d;
                best = f;
            }
        }
        CHECK(t, ps.sk.label[best] == s->bones[b].part, "tip of %s labelled %s", tips[k],
              s->parts[ps.sk.label[best]]);
    }
    pn_free(V);
    pn_synth_skin_free(&ps.sk);
    pn_mesh_free(&ps.m);
}

/* For every named pose: the vertices that move touch the posed parts or parts adjacent to them;
 * the rest do not move at all; the posed part moves by at least min_move (metres). */
static void check_locality(pn_test_ctx *t, pn_synth_kind kind, int nv, double min_move) {
    posed_set ps;
    if (!setup(t, &ps, kind, nv)) {
        pn_mesh_free(&ps.m);
        return;
    }
    const pn_synth_skeleton *s = ps.id.skel;
    unsigned *vmask = pn_calloc((size_t)ps.m.nv, sizeof *vmask);
    double *V = pn_malloc_array((size_t)ps.m.nv * 3, sizeof(double));
    for (int f = 0; f < ps.m.nf; f++)
        for (int k = 0; k < 3; k++) vmask[ps.m.F[3 * f + k]] |= 1u << ps.sk.label[f];
    for (int i = 0; i < s->n_named; i++) {
        unsigned posed = 0, near = 0;
        for (int j = 0; j < s->named[i].nset; j++)
            posed |= 1u << s->bones[s->named[i].set[j].bone].part;
        for (int v = 0; v < ps.m.nv; v++)
            if (vmask[v] & posed) near |= vmask[v];
        near &= ~posed;
        /* the posed part touches only its parent part: fingers the palm, limbs the torso */
        unsigned parent = 0;
        for (int j = 0; j < s->named[i].nset; j++) {
            int b = s->named[i].set[j].bone;
            while (b >= 0 && (posed >> s->bones[b].part & 1)) b = s->bones[b].parent;
            if (b >= 0) parent |= 1u << s->bones[b].part;
        }
        CHECK(t, near == parent, "%s: parts adjacent to the posed part are %#x, expected %#x",
              s->named[i].name, near, parent);
        pn_synth_pose p;
        pn_synth_pose_named(&p, s, i);
        pn_synth_skin_apply(V, &ps.sk, &ps.m, &ps.id, &p);
        int moved = 0, moved_in = 0, bad = -1;
        double max_in = 0;
        for (int v = 0; v < ps.m.nv; v++) {
            double d = 0;
            for (int c = 0; c < 3; c++)
                d += (V[3 * v + c] - ps.m.V[3 * v + c]) * (V[3 * v + c] - ps.m.V[3 * v + c]);
            if (d == 0) continue;
            moved++;
            if (vmask[v] & posed) {
                moved_in++;
                max_in = fmax(max_in, sqrt(d));
            }
            if (!(vmask[v] & (posed | parent)) && bad < 0) bad = v;
        }
        CHECK(t, bad < 0, "%s: vertex %d (parts %#x) moved", s->named[i].name, bad,
              bad < 0 ? 0 : vmask[bad]);
        CHECK(t, max_in >= min_move, "%s: the posed part moves only %g m", s->named[i].name,
              max_in);
        pn_test_note_error(t, "moved vertices outside the posed part (fraction)",
                           moved ? 1.0 - (double)moved_in / moved : 0);
    }
    pn_free(V);
    pn_free(vmask);
    pn_synth_skin_free(&ps.sk);
    pn_mesh_free(&ps.m);
}

PN_TEST(synth, locality_hand) { check_locality(t, PN_SYNTH_HAND, 1000, 0.01); }
PN_TEST(synth, locality_body) { check_locality(t, PN_SYNTH_BODY, 1500, 0.05); }
