/*
 * version.c - the version of the library linked at run time.
 */
#include "reflecta/version.h"

const char *rf_version_string(void)
{
    return RF_VERSION_STRING;
}
