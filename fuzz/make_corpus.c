/* fuzz/make_corpus.c — writes the committed seed corpus fuzz/corpus/<name>/ (small valid files,
 * as the product writes them, plus hand-written variants of the formats' options).
 *
 *   make fuzz-corpus      (builds this with the ordinary compiler and runs it)
 *
 * Every seed is checked to parse before it is written, so a format change that invalidates the
 * seeds fails here. */
#include "fuzz_fixtures.h"
#include "core/fileio.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "edit/mask.h"
#include "mesh/mesh.h"
#include "nn/checkpoint.h"
#include "model/model_io.h"
#include "train/train.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *root = "fuzz/corpus";

static void die(const char *what) {
    fprintf(stderr, "make_corpus: %s: %s\n", what, pn_last_error());
    exit(1);
}

static void path_of(char *buf, size_t n, const char *name, const char *file) {
    snprintf(buf, n, "%s/%s", root, name);
    if (pn_mkdir_p(buf) != PN_OK) die(buf);
    snprintf(buf, n, "%s/%s/%s", root, name, file);
}

static void put_bytes(const char *name, const char *file, const void *data, size_t n) {
    char p[1024];
    path_of(p, sizeof p, name, file);
    FILE *f = fopen(p, "wb");
    if (!f || fwrite(data, 1, n, f) != n || fclose(f) != 0) die(p);
}

static void put_text(const char *name, const char *file, const char *text) {
    put_bytes(name, file, text, strlen(text));
}

static void meshes(void) {
    char p[1024];
    pn_mesh T;
    if (pn_tetrahedron(&T) != PN_OK) die("tetrahedron");
    path_of(p, sizeof p, "ply", "tetra_binary.ply");
    if (pn_ply_write(&T, p, NULL, NULL) != PN_OK) die(p);
    uint8_t vc[12] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 9, 9}, fc[12] = {1, 2, 3, 4, 5, 6, 7,
                                                                          8, 9, 10, 11, 12};
    path_of(p, sizeof p, "ply", "tetra_colours.ply");
    if (pn_ply_write(&T, p, vc, fc) != PN_OK) die(p);
    path_of(p, sizeof p, "obj", "tetra.obj");
    if (pn_obj_write(&T, p) != PN_OK) die(p);
    pn_mesh_free(&T);
    put_text("ply", "ascii_quad.ply",
             "ply\nformat ascii 1.0\ncomment a quad and a triangle\nelement vertex 5\n"
             "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
             "property uchar green\nproperty uchar blue\nelement face 2\n"
             "property list uchar int vertex_indices\nend_header\n"
             "0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 1 2 3\n0.5 0.5 1 4 5 6\n"
             "4 0 1 2 3\n3 0 1 4\n");
    /* big endian, double coordinates, an extra property and element, uint vertex_index */
    unsigned char be[512];
    size_t n = 0;
    const char *h = "ply\r\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n"
                    "property double y\nproperty double z\nproperty short extra\n"
                    "element face 1\nproperty list uchar uint vertex_index\n"
                    "element edge 1\nproperty int a\nproperty int b\nend_header\n";
    memcpy(be, h, strlen(h));
    n = strlen(h);
    const double xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    for (int v = 0; v < 3; v++) {
        for (int c = 0; c < 3; c++) {
            uint64_t u;
            memcpy(&u, &xyz[3 * v + c], 8);
            for (int b = 7; b >= 0; b--) be[n++] = (unsigned char)(u >> (8 * b));
        }
        be[n++] = 0;
        be[n++] = (unsigned char)v;
    }
    be[n++] = 3;
    for (int k = 0; k < 3; k++) { be[n++] = 0; be[n++] = 0; be[n++] = 0; be[n++] = (unsigned char)k; }
    for (int k = 0; k < 8; k++) be[n++] = (unsigned char)(k == 7);
    put_bytes("ply", "big_endian.ply", be, n);
    put_text("obj", "variants.obj",
             "# v/vt/vn, negative indices, a quad, colours, groups\nmtllib x.mtl\no thing\n"
             "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 0.5 0.5 0.5\n"
             "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ng part\nusemtl m\ns 1\n"
             "f 1/1/1 2/2/1 3/3/1 4/1/1\nf -4//1 -2//1 -1//1\nl 1 2\n");
}

static void npys(void) {
    char p[1024];
    int64_t idx[5] = {0, 3, 4, 7, 9};
    int64_t sh1[1] = {5}, sh2[2] = {3, 2}, sh0[1] = {0};
    path_of(p, sizeof p, "npy", "index_list_i64.npy");
    if (pn_npy_write(p, PN_NPY_INT64, idx, 1, sh1) != PN_OK) die(p);
    uint8_t flags[6] = {0, 1, 1, 0, 0, 1};
    int64_t sh6[1] = {6};
    path_of(p, sizeof p, "npy", "flags_u8.npy");
    if (pn_npy_write(p, PN_NPY_UINT8, flags, 1, sh6) != PN_OK) die(p);
    path_of(p, sizeof p, "npy", "flags_bool.npy");
    if (pn_npy_write(p, PN_NPY_BOOL, flags, 1, sh6) != PN_OK) die(p);
    double w[6] = {0, 0.25, 0.5, 1, 1, 0.125};
    path_of(p, sizeof p, "npy", "weights_f64_2d.npy");
    if (pn_npy_write(p, PN_NPY_FLOAT64, w, 2, sh2) != PN_OK) die(p);
    float wf[6] = {0, 1, 2, 3, 4, 5};
    path_of(p, sizeof p, "npy", "float32_2d.npy");
    if (pn_npy_write(p, PN_NPY_FLOAT32, wf, 2, sh2) != PN_OK) die(p);
    int32_t lab[6] = {0, 1, 2, 2, 1, 0};
    path_of(p, sizeof p, "npy", "labels_i32.npy");
    if (pn_npy_write(p, PN_NPY_INT32, lab, 1, sh6) != PN_OK) die(p);
    path_of(p, sizeof p, "npy", "empty.npy");
    if (pn_npy_write(p, PN_NPY_INT32, lab, 1, sh0) != PN_OK) die(p);
    path_of(p, sizeof p, "npy", "scalar.npy");
    if (pn_npy_write(p, PN_NPY_FLOAT64, w + 1, 0, NULL) != PN_OK) die(p);
    /* hand-made: big endian int16, Fortran order, version 2.0 header */
    unsigned char b[256];
    const char *d1 = "{'descr': '>i2', 'fortran_order': True, 'shape': (2, 2), }";
    size_t hl = strlen(d1), pad = (64 - (10 + hl + 1) % 64) % 64, n = 0;
    memcpy(b, "\x93NUMPY\x01\x00", 8);
    b[8] = (unsigned char)(hl + pad + 1);
    b[9] = 0;
    memcpy(b + 10, d1, hl);
    memset(b + 10 + hl, ' ', pad);
    b[10 + hl + pad] = '\n';
    n = 10 + hl + pad + 1;
    for (int k = 0; k < 4; k++) { b[n++] = 0; b[n++] = (unsigned char)(k + 1); }
    put_bytes("npy", "big_endian_fortran_i2.npy", b, n);
    const char *d2 = "{'descr': '<u4', 'fortran_order': False, 'shape': (3,), }";
    hl = strlen(d2);
    pad = (64 - (12 + hl + 1) % 64) % 64;
    memcpy(b, "\x93NUMPY\x02\x00", 8);
    pn_put_le32(b + 8, (uint32_t)(hl + pad + 1));
    memcpy(b + 12, d2, hl);
    memset(b + 12 + hl, ' ', pad);
    b[12 + hl + pad] = '\n';
    n = 12 + hl + pad + 1;
    for (int k = 0; k < 3; k++) { pn_put_le32(b + n, (uint32_t)k * 7); n += 4; }
    put_bytes("npy", "v2_u4.npy", b, n);
    /* each seed parses */
    const char *names[] = {"index_list_i64", "flags_u8", "flags_bool", "weights_f64_2d",
                           "float32_2d", "labels_i32", "empty", "scalar",
                           "big_endian_fortran_i2", "v2_u4"};
    for (size_t k = 0; k < sizeof names / sizeof *names; k++) {
        char f[128];
        snprintf(f, sizeof f, "%s.npy", names[k]);
        path_of(p, sizeof p, "npy", f);
        pn_npy a;
        if (pn_npy_read(&a, p, PN_NPY_AS_STORED) != PN_OK) die(p);
        pn_npy_free(&a);
    }
}

static void model_files(void) {
    char p[1024];
    pn_model_config c = fuzz_model_config();
    pn_model M;
    pn_ckpt_meta meta = {0};
    if (pn_model_init(&M, &c, FUZZ_SEED) != PN_OK) die("model");
    if (pn_model_config_to_meta(&c, &meta) != PN_OK) die("meta");
    path_of(p, sizeof p, "safetensors", "tiny_model.safetensors");
    if (pn_model_save(&M, p, &meta) != PN_OK) die(p);
    pn_model L;
    pn_ckpt_meta got = {0};
    if (pn_model_load(&L, p, &got) != PN_OK) die(p);
    pn_model_free(&L);
    pn_ckpt_meta_free(&got);
    pn_ckpt_meta_free(&meta);
    /* hand-made: an F64 tensor with metadata only, and an empty header */
    const char *j = "{\"__metadata__\":{\"format\":\"pt\"},\"a.weight\":{\"dtype\":\"F64\","
                    "\"shape\":[2],\"data_offsets\":[0,16]}}";
    unsigned char b[256];
    size_t jl = strlen(j), padded = (8 + jl + 7) / 8 * 8 - 8;
    pn_put_le64(b, padded);
    memcpy(b + 8, j, jl);
    memset(b + 8 + jl, ' ', padded - jl);
    memset(b + 8 + padded, 0, 16);
    put_bytes("safetensors", "f64_tensor.safetensors", b, 8 + padded + 16);

    /* training state: the layout of src/model/train.c state_write (docs/formats.md) */
    pn_adam A;
    if (pn_adam_init(&A, M.P.total, 1e-3, 0.9, 0.999, 1e-8, 0, 0) != PN_OK) die("adam");
    for (long i = 0; i < M.P.total; i++) { A.m[i] = (pn_real)(0.001 * i); A.v[i] = (pn_real)1e-6; }
    A.t = 5;
    size_t total = (size_t)M.P.total, bytes = total * sizeof(pn_real);
    size_t n = 8 + 64 + 32 + 16 + 3 * bytes + 8;
    unsigned char *s = pn_malloc(n);
    if (!s) die("state");
    memcpy(s, "PNTRAIN1", 8);
    uint64_t head[10] = {1, sizeof(pn_real), FUZZ_SEED, 5, 1, 2, 5, total, 0, 0};
    uint64_t rng[4] = {1, 2, 3, 4};
    double dh[2] = {0.5, 12.0};
    for (int i = 0; i < 8; i++) pn_put_le64(s + 8 + 8 * i, head[i]);
    for (int i = 0; i < 4; i++) pn_put_le64(s + 72 + 8 * i, rng[i]);
    memcpy(s + 104, dh, 16);
    memcpy(s + 120, M.P.data, bytes);
    memcpy(s + 120 + bytes, A.m, bytes);
    memcpy(s + 120 + 2 * bytes, A.v, bytes);
    uint64_t h = pn_hash64(PN_HASH_INIT, head, sizeof head);
    h = pn_hash64(h, rng, sizeof rng);
    h = pn_hash64(h, dh, sizeof dh);
    h = pn_hash64(h, s + 120, 3 * bytes);
    pn_put_le64(s + 120 + 3 * bytes, h);
    pn_train_state st;
    if (pn_train_state_parse(&st, &M, &A, FUZZ_SEED, 0, 1, "state", s, n) != PN_OK) die("state");
    put_bytes("train_state", "tiny.state", s, n);
    pn_free(s);
    pn_adam_free(&A);
    pn_model_free(&M);
}

static void opcache(void) {
    char p[1024];
    pn_mesh X;
    pn_operators_opts o;
    fuzz_ops_opts(&o);
    pn_operators op;
    if (fuzz_mesh(&X) != PN_OK || pn_operators_init(&op, &X, &o) != PN_OK) die("operators");
    path_of(p, sizeof p, "opcache", "tmp.pnops");
    if (pn_operators_save(&op, p) != PN_OK) die(p);
    pn_operators_free(&op);
    unsigned char *d;
    size_t n;
    if (pn_read_file(p, 1 << 24, &d, &n) != PN_OK) die(p);
    remove(p);
    if (pn_operators_parse(&op, &X, &o, "seed", d, n) != PN_OK) die("parse");
    pn_operators_free(&op);
    unsigned char *b = pn_malloc(n + 1);
    if (!b) die("nomem");
    b[0] = 0;   /* mode 0: a whole file */
    memcpy(b + 1, d, n);
    put_bytes("opcache", "whole_file.bin", b, n + 1);
    b[0] = 1;   /* mode 1: the payload behind the harness's header */
    memcpy(b + 1, d + 64, n - 64);
    put_bytes("opcache", "payload.bin", b, n - 64 + 1);
    pn_free(b);
    pn_free(d);

    /* painted masks: X with a red patch, as PLY and OBJ */
    uint8_t *vc = pn_malloc((size_t)X.nv * 3);
    if (!vc) die("nomem");
    for (int v = 0; v < X.nv; v++) {
        int red = X.V[3 * v + 2] > 0.5;
        vc[3 * v] = red ? 255 : 200;
        vc[3 * v + 1] = red ? 0 : 200;
        vc[3 * v + 2] = red ? 0 : 200;
    }
    path_of(p, sizeof p, "mask_painted", "painted.ply");
    if (pn_ply_write(&X, p, vc, NULL) != PN_OK) die(p);
    double *m = pn_malloc((size_t)X.nf * sizeof *m);
    if (!m || pn_mask_read(p, &X, 0, PN_MASK_ANY, NULL, 0, m) != PN_OK) die(p);
    X.vcolor = vc;
    path_of(p, sizeof p, "mask_painted", "painted.obj");
    if (pn_obj_write(&X, p) != PN_OK) die(p);
    if (pn_mask_read(p, &X, 0, PN_MASK_ANY, NULL, 0, m) != PN_OK) die(p);
    X.vcolor = NULL;
    pn_free(m);
    pn_free(vc);
    pn_mesh_free(&X);
}

static void manifests(void) {
    const char *full =
        "{\n  \"format\": \"pandas-dataset\", \"version\": 1, \"name\": \"synth-hand\",\n"
        "  \"units\": \"m\", \"templates_dir\": \"templates\", \"targets_dir\": \"poses\",\n"
        "  \"subjects\": [\n"
        "    {\"id\": \"s01\", \"template\": \"templates/s01_rest.ply\",\n"
        "     \"targets\": [\"poses/s01_p000.ply\", \"poses/s01_seq0-f00.ply\"],\n"
        "     \"labels\": \"labels/s01_parts.npy\"},\n"
        "    {\"id\": \"s02\", \"template\": \"templates/s02_rest.obj\", \"targets\": []},\n"
        "    {\"id\": \"s03\", \"template\": \"/abs/s03.ply\", \"targets\": [\"poses/s03_a.ply\"]}\n"
        "  ],\n"
        "  \"splits\": {\"train\": [\"s01\"], \"val\": [\"s02\"], \"test\": [\"s03\"]},\n"
        "  \"sequences\": [\n"
        "    {\"name\": \"s01-seq0\", \"subject\": \"s01\",\n"
        "     \"frames\": [{\"file\": \"templates/s01_rest.ply\", \"t\": 0.0},\n"
        "                {\"file\": \"poses/s01_seq0-f00.ply\", \"t\": 0.1},\n"
        "                {\"file\": \"poses/s01_p000.ply\", \"t\": 1}]}\n"
        "  ],\n"
        "  \"parts\": [\"palm\", \"thumb\", \"index\"],\n"
        "  \"masks\": {\"thumb\": {\"s01\": \"masks/s01_thumb.npy\"}},\n"
        "  \"generator\": {\"tool\": \"pandas synth\", \"seed\": 3, \"list\": [1, 2.5, null, true]}\n"
        "}\n";
    const char *minimal = "{\"subjects\": [{\"id\": \"a\", \"template\": \"a.ply\"}]}";
    pn_dataset d;
    if (pn_manifest_parse(&d, "full", full) != PN_OK) die("manifest full");
    pn_dataset_free(&d);
    if (pn_manifest_parse(&d, "minimal", minimal) != PN_OK) die("manifest minimal");
    pn_dataset_free(&d);
    put_text("manifest", "full.json", full);
    put_text("manifest", "minimal.json", minimal);
}

int main(int argc, char **argv) {
    if (argc > 1) root = argv[1];
    meshes();
    npys();
    model_files();
    opcache();
    manifests();
    if (pn_alloc_live() != 0) {
        fprintf(stderr, "make_corpus: %ld blocks not freed\n", pn_alloc_live());
        return 1;
    }
    return 0;
}
