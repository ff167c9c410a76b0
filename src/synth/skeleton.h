/* src/synth/skeleton.h — articulated skeletons as data: bones, shape primitives, joint ranges,
 * identities (proportions drawn from a seed) and poses (joint angles -> rigid bone transforms).
 *
 * A skeleton is a table of bones.  Bone b has a head (its joint), a rest direction d_b (unit), a
 * length and a local frame F_b = [x y z] with y = d_b, z = the skeleton's `up` made orthogonal to
 * y, x = y × z.  Each bone carries shape primitives (round cones, ellipsoids) written in its frame.
 * A pose gives three angles per bone (flex, abd, twist, radians); the joint rotation in the bone
 * frame is Q = Rz(abd) · Rx(-flex) · Ry(twist) (so +flex turns the bone towards -z of its frame:
 * the palm for the hand, the back for the body), and the rest-to-posed map of bone b is
 *     M_b(p) = M_parent(h_b + F_b Q F_bᵀ (p - h_b)),   M_root's parent = identity.
 * Shape legend: nb bones, np primitives, M_b stored as A (3×3 row-major) and t (3): p' = A p + t.
 */
#ifndef PN_SYNTH_SKELETON_H
#define PN_SYNTH_SKELETON_H

#include "mesh/mesh.h"
#include "core/rng.h"

#define PN_SYNTH_MAX_BONES  24
#define PN_SYNTH_MAX_PRIMS  40
#define PN_SYNTH_MAX_PARTS  8
#define PN_SYNTH_MAX_GROUPS 8

typedef enum pn_synth_kind { PN_SYNTH_HAND = 0, PN_SYNTH_BODY = 1 } pn_synth_kind;

typedef enum pn_synth_prim_kind {
    PN_SYNTH_PRIM_BONE = 0,  /* round cone from the bone's head to its tail, radii r0 -> r1 */
    PN_SYNTH_PRIM_CONE,      /* round cone p0 -> p1 (bone frame), radii r0 -> r1 */
    PN_SYNTH_PRIM_ELLIPSOID, /* centre p0 (bone frame), semi-axes p1 (along the frame axes) */
} pn_synth_prim_kind;

typedef struct pn_synth_prim_def {
    pn_synth_prim_kind kind;
    double p0[3], p1[3]; /* metres, bone frame relative to the head (before scaling) */
    double r0, r1;       /* metres */
} pn_synth_prim_def;

typedef struct pn_synth_bone_def {
    const char *name;
    int parent;       /* bone index, -1 for the root (index 0) */
    int part;         /* index into the skeleton's part names */
    int at_tail;      /* 1: head = parent's tail; 0: head = parent head + F_parent·offset */
    double offset[3]; /* parent frame, metres (unused when at_tail) */
    double dir[3];    /* rest direction in world coordinates (normalised on use) */
    double length;    /* metres */
    int len_group, rad_group; /* identity factors scaling the length / the radii */
    int wide; /* 1: x extents (and children's x offsets) scale by the width factor */
    int nprim;
    pn_synth_prim_def prim[6];
    double flex[2], abd[2], twist[2]; /* joint ranges in degrees, [lo, hi] */
} pn_synth_bone_def;

typedef struct pn_synth_angle_set {
    int bone;
    double flex, abd, twist;
} pn_synth_angle_set;

typedef struct pn_synth_named_pose_def {
    const char *name; /* '-' inside names, never '_' (the subject key ends at '_') */
    int nset;
    pn_synth_angle_set set[4]; /* degrees; bones not listed stay at rest */
} pn_synth_named_pose_def;

typedef struct pn_synth_skeleton {
    const char *name; /* "hand", "body" */
    int nbones;
    const pn_synth_bone_def *bones;
    int nparts;
    const char *const *parts;
    int n_len_groups, n_rad_groups;
    double scale_range[2];                    /* global scale of an identity, uniform in [lo, hi] */
    double len_sigma, rad_sigma, width_sigma; /* per-group relative spreads (uniform ±sigma) */
    double thick_sigma;                       /* global thickness spread, applied to every radius */
    double up[3];                             /* frame reference direction */
    double blend;           /* smooth-union width k of the implicit surface (metres) */
    double skin_delta;      /* skinning blend width (metres, see skin.h) */
    int open;               /* 1: the surface is cut by the plane y = cut_y (hand at the wrist) */
    double cut_y;           /* metres (before identity scaling; scales with the root length) */
    double random_fraction; /* random poses draw each angle in the central fraction of its range */
    int n_named;
    const pn_synth_named_pose_def *named;
    int default_vertices;
    double typical_area; /* m², of the mean identity: only sizes the polygoniser's grid */
    double grid_ratio;   /* polygoniser grid spacing = target edge length / grid_ratio */
} pn_synth_skeleton;

/* The built-in skeletons (static data, never freed). */
const pn_synth_skeleton *pn_synth_skeleton_get(pn_synth_kind kind);

/* An identity: the skeleton with proportions applied, in rest pose, world coordinates. */
typedef struct pn_synth_prim {
    int bone;
    pn_synth_prim_kind kind; /* BONE prims are resolved to CONE */
    double a[3], b[3];       /* cone endpoints, or ellipsoid centre (a) */
    double r0, r1;           /* cone radii */
    double R[9];             /* ellipsoid: rows are its axes (world) */
    double ax[3];            /* ellipsoid semi-axes */
    double c[3], rad;        /* bounding sphere (for culling in the field) */
} pn_synth_prim;

typedef struct pn_synth_identity {
    const pn_synth_skeleton *skel; /* borrowed static table */
    int nb, np;
    double head[PN_SYNTH_MAX_BONES][3], tail[PN_SYNTH_MAX_BONES][3];
    double frame[PN_SYNTH_MAX_BONES][9]; /* columns x y z, row-major 3×3 */
    double length[PN_SYNTH_MAX_BONES];
    pn_synth_prim prim[PN_SYNTH_MAX_PRIMS];
    double cut_y; /* world cut plane (open skeletons) */
    double scale; /* global scale drawn for this identity */
    double len_f[PN_SYNTH_MAX_GROUPS], rad_f[PN_SYNTH_MAX_GROUPS], width_f;
} pn_synth_identity;

/* Builds identity `index` of the dataset with seed `seed`: its own random stream (derived from
 * seed, skeleton name and index, so identity i does not depend on how many are drawn).  index -1
 * gives the skeleton's mean proportions (every factor 1, any seed).  Never fails. */
void pn_synth_identity_make(pn_synth_identity *id, const pn_synth_skeleton *skel, uint64_t seed,
                            int index);

/* Joint angles (radians) for every bone: angles[b*3 + {0,1,2}] = flex, abd, twist. */
typedef struct pn_synth_pose {
    double angles[PN_SYNTH_MAX_BONES * 3];
} pn_synth_pose;

void pn_synth_pose_rest(pn_synth_pose *p);
/* Each angle uniform in [f·lo, f·hi] with f = random_fraction (ranges contain 0, so this is the
 * range shrunk towards rest).  Draws three numbers per bone from r, in bone order. */
void pn_synth_pose_random(pn_synth_pose *p, const pn_synth_skeleton *skel, pn_rng *r);
/* Named pose i (0 <= i < skel->n_named). */
void pn_synth_pose_named(pn_synth_pose *p, const pn_synth_skeleton *skel, int i);
/* p = (1 - t)·a + t·b per angle: t = 0 gives a and t = 1 gives b exactly. */
void pn_synth_pose_lerp(pn_synth_pose *p, const pn_synth_pose *a, const pn_synth_pose *b, double t);

/* Rest-to-posed affine maps of every bone: A[b*9..] (3×3 row-major) and t[b*3..] (nb×3). */
void pn_synth_bone_transforms(double *A, double *t, const pn_synth_identity *id,
                              const pn_synth_pose *p);

/* Index of a bone / part by name, -1 when absent. */
int pn_synth_bone_index(const pn_synth_skeleton *skel, const char *name);
int pn_synth_part_index(const pn_synth_skeleton *skel, const char *name);

#endif
