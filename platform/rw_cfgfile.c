/* rw_cfgfile.c - configuration from a file and the command line. */
#include "rw_cfgfile.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_file.h"

int rw_config_load(rw_config *cfg, const char *path, int argc, char **argv, char *err,
                   size_t errlen)
{
    char msg[512];
    rw_config_defaults(cfg);
    if (path) {
        char *text;
        size_t len;
        int rc = rw_file_read_all(path, 1 << 20, &text, &len);
        if (rc != RW_OK) {
            snprintf(err, errlen, "%s: cannot read configuration: %s", path, rw_strerror(rc));
            return rc;
        }
        rc = rw_config_parse(cfg, text, len, path, err, errlen);
        free(text);
        if (rc != RW_OK)
            return rc;
    }
    for (int i = 0; i < argc; i++) {
        const char *set = NULL;
        char buf[300];
        if (strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
            set = argv[++i];
        } else if (strcmp(argv[i], "--step") == 0 && i + 1 < argc) {
            snprintf(buf, sizeof buf, "flow.step=%s", argv[++i]);
            set = buf;
        } else if (strcmp(argv[i], "--window") == 0 && i + 1 < argc) {
            snprintf(buf, sizeof buf, "fusion.window_s=%s", argv[++i]);
            set = buf;
        } else if (strcmp(argv[i], "--fps") == 0 && i + 1 < argc) {
            snprintf(buf, sizeof buf, "input.fps=%s", argv[++i]);
            set = buf;
        }
        if (set) {
            int rc = rw_config_set_arg(cfg, set, msg, sizeof msg);
            if (rc != RW_OK) {
                snprintf(err, errlen, "command line: %s", msg);
                return rc;
            }
        }
    }
    int rc = rw_config_validate(cfg, msg, sizeof msg);
    if (rc != RW_OK)
        snprintf(err, errlen, "%s", msg);
    return rc;
}
