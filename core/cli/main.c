/*
 * main.c — the `handshape` command-line tool: a thin client of the public
 * C API (handshape.h). Each sub-command lives in its own cli_*.c file.
 */
#include "cli.h"

#include <stdio.h>
#include <string.h>

static const cli_command commands[] = {
    {"export", "write a personalized rigged hand (or the model's modes) as glTF 2.0 (.glb/.gltf)", cli_export},
    {"fit", "personalize a model to a new user from one or more frames, export the hand", cli_fit},
    {"info", "describe a model file (.hsm): sizes, beta sigma, mean shape, metadata", cli_info},
    {"learn", "learn a hand shape model from a dataset of depth scans", cli_learn},
    {"synth", "generate a synthetic dataset of depth scans with ground truth", cli_synth},
    {"template", "build the standard template hand and write it out", cli_template},
    {"version", "print the library version", cli_version},
};

static void usage(FILE *f) {
    fprintf(f, "usage: handshape <command> [options]\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].help);
    fprintf(f, "\n'handshape <command> --help' describes a command.\n");
}

int main(int argc, char **argv) {
    if (argc < 2) { usage(stderr); return 2; }
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name)) return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "handshape: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
