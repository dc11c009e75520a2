/* rw_cfgfile.h - the configuration as a program sees it: defaults, then
 * the INI file (if any), then --set S.K=V / --step N / --window S / --fps F
 * options from the command line; one message on failure. Shared by ripwatch
 * and the tools. */
#ifndef RW_CFGFILE_H
#define RW_CFGFILE_H

#include <stddef.h>

#include "rw_config.h"

/* argv is scanned for "--set X", "--step N" (flow.step), "--window S"
 * (fusion.window_s) and "--fps F" (input.fps); other arguments are ignored.
 * err gets "file:line: message" or "command line: ...". */
int rw_config_load(rw_config *cfg, const char *path, int argc, char **argv, char *err,
                   size_t errlen);

#endif
