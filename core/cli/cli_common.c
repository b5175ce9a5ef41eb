/* cli_common.c — error reporting and small commands shared by the CLI. */
#include "cli.h"

#include <stdio.h>

int cli_fail(const char *what, hs_status st) {
    fprintf(stderr, "handshape: %s: %s: %s\n", what, hs_status_str(st), hs_last_error());
    return 1;
}

int cli_version(int argc, char **argv) {
    (void)argc; (void)argv;
    printf("handshape %d.%d.%d (library %s)\n", HS_VERSION_MAJOR, HS_VERSION_MINOR, HS_VERSION_PATCH,
           hs_version_string());
    if (hs_version() != HS_VERSION) {
        fprintf(stderr, "handshape: warning: library version %d differs from the CLI's %d\n",
                hs_version(), HS_VERSION);
        return 1;
    }
    return 0;
}
