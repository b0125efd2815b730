/*
 * The header's SHAKETRAY_VERSION_MAJOR/_MINOR/_PATCH name the library that is loaded:
 * "MAJOR.MINOR.PATCH" equals shaketray_version(). Exit status 1 and both versions when not.
 * Built against an installed shaketray by tests/install.sh.
 */
#include <stdio.h>
#include <string.h>

#include "shaketray.h"

int main(void) {
    char header[64];
    snprintf(header, sizeof header, "%d.%d.%d", SHAKETRAY_VERSION_MAJOR, SHAKETRAY_VERSION_MINOR,
             SHAKETRAY_VERSION_PATCH);
    if (strcmp(header, shaketray_version()) != 0) {
        fprintf(stderr, "the header is version %s, the library %s\n", header, shaketray_version());
        return 1;
    }
    printf("version = %s\n", header);
    return 0;
}
