/* SPDX-License-Identifier: MIT */
/* The header's version macros, flexinv_version() and CMake's
 * project(VERSION) must agree (the build passes the latter in). */
#include "flexinv.h"
#include "harness.h"

#include <string.h>

#define STR2(x) #x
#define STR(x) STR2(x)

int main(void)
{
    const char *macros = STR(FLEXINV_VERSION_MAJOR) "." STR(FLEXINV_VERSION_MINOR) "." STR(
        FLEXINV_VERSION_PATCH);
    CHECK(strcmp(flexinv_version(), macros) == 0, "flexinv_version() %s, macros %s",
          flexinv_version(), macros);
    CHECK(strcmp(FLEXINV_PROJECT_VERSION, macros) == 0, "CMake project version %s, macros %s",
          FLEXINV_PROJECT_VERSION, macros);
    return harness_summary("test_version");
}
