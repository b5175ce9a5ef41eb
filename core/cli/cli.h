/* cli.h — what the CLI's command files share. */
#ifndef HS_CLI_H
#define HS_CLI_H

#include "handshape.h"

typedef struct cli_command {
    const char *name, *help;
    int (*run)(int argc, char **argv);
} cli_command;

/* Print "handshape: <what>: <status>: <library message>" and return 1. */
int cli_fail(const char *what, hs_status st);

int cli_info(int argc, char **argv);
int cli_export(int argc, char **argv);
int cli_version(int argc, char **argv);
int cli_template(int argc, char **argv);
int cli_synth(int argc, char **argv);
int cli_learn(int argc, char **argv);
int cli_fit(int argc, char **argv);

#endif
