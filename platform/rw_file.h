/* rw_file.h - file helpers at the platform edge: whole-file reads and
 * atomic writes (temporary file in the same directory, fsync, rename), so a
 * reader never sees a half-written output and a crash leaves the previous
 * good file in place. Errors are ripwatch codes; errno is converted here. */
#ifndef RW_FILE_H
#define RW_FILE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* Read a whole file (at most max_bytes) into a malloc'd, NUL-terminated
 * buffer. Returns RW_ERANGE when the file is larger. */
int rw_file_read_all(const char *path, size_t max_bytes, char **data, size_t *len);

/* Write len bytes to path atomically. */
int rw_file_write_atomic(const char *path, const void *data, size_t len);

/* Remove the temporaries "NAME.tmp.PID" that rw_file_write_atomic left in
 * dir when process PID was killed mid-write (a process that still runs
 * keeps its own). Returns how many were removed. */
int rw_file_remove_stale_tmp(const char *dir);

/* Create a directory and its parents (mode 0755); existing is fine. */
int rw_mkdir_p(const char *path);

/* An output directory, checked before any work is done: created if missing
 * (rw_mkdir_p), then a file is created in it and removed again
 * (".write-test.tmp.PID", which rw_file_remove_stale_tmp clears should the
 * process die in between). On failure err gets one line naming dir and
 * what is wrong ("DIR: cannot create output directory: ...", "DIR: cannot
 * write in the output directory: ..."). */
int rw_dir_check_writable(const char *dir, char *err, size_t errlen);

/* s as a JSON string (quotes, backslash and control bytes escaped; NULL as
 * ""), for the JSON files the platform writes. */
void rw_json_string(FILE *f, const char *s);

#endif
