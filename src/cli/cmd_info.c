/* src/cli/cmd_info.c — `pandas info TOPIC ...`: dispatch to the topics of src/cli/info.def. */
#include "cli/cli.h"

#include <string.h>

typedef struct { const char *name; int (*fn)(int, char **); const char *summary; } topic;

static const topic topics[] = {
#define PN_INFO(name, summary) {#name, pn_info_##name, summary},
#include "cli/info.def"
#undef PN_INFO
};

static void usage(FILE *f) {
    fprintf(f, "usage: pandas info TOPIC [options] ...\n\nTopics:\n");
    for (size_t i = 0; i < sizeof topics / sizeof topics[0]; i++)
        fprintf(f, "  %-9s %s\n", topics[i].name, topics[i].summary);
    fprintf(f, "\nEvery topic takes --json (machine-readable output on stdout) and --help.\n"
               "\nExample:\n  pandas info mesh hand.ply --json\n");
}

int pn_cmd_info(int argc, char **argv) {
    if (argc < 2) { usage(stderr); return 2; }
    if (cli_is_help(argv[1])) { usage(stdout); return 0; }
    for (size_t i = 0; i < sizeof topics / sizeof topics[0]; i++)
        if (!strcmp(argv[1], topics[i].name)) {
            char name[64];
            snprintf(name, sizeof name, "info %s", topics[i].name);
            char *saved = argv[1];
            argv[1] = name;   /* argv[0] of the topic = "info <topic>" for messages */
            int rc = topics[i].fn(argc - 1, argv + 1);
            argv[1] = saved;
            return rc;
        }
    return cli_usage_error("info", "unknown topic '%s' (mesh, dataset or ops)", argv[1]);
}
