/* rw_file.c - whole-file reads and atomic writes (see rw_file.h). */
#include "rw_file.h"

#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "rw_error.h"

int rw_file_read_all(const char *path, size_t max_bytes, char **data, size_t *len)
{
    *data = NULL;
    *len = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return RW_ERRNO(errno);
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return RW_ERRNO(e);
    }
    if (S_ISDIR(st.st_mode)) {
        close(fd);
        return RW_ERRNO(EISDIR);
    }
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap + 1);
    if (!buf) {
        close(fd);
        return RW_ENOMEM;
    }
    for (;;) {
        if (n == cap) {
            if (cap >= max_bytes) {
                free(buf);
                close(fd);
                return RW_ERANGE;
            }
            size_t ncap = cap * 2 > max_bytes ? max_bytes : cap * 2;
            char *nb = realloc(buf, ncap + 1);
            if (!nb) {
                free(buf);
                close(fd);
                return RW_ENOMEM;
            }
            buf = nb;
            cap = ncap;
        }
        ssize_t r = read(fd, buf + n, cap - n);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            int e = errno;
            free(buf);
            close(fd);
            return RW_ERRNO(e);
        }
        if (r == 0)
            break;
        n += (size_t)r;
    }
    close(fd);
    buf[n] = '\0';
    *data = buf;
    *len = n;
    return RW_OK;
}

static int write_full(int fd, const uint8_t *p, size_t len)
{
    while (len > 0) {
        ssize_t w = write(fd, p, len);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return RW_ERRNO(errno);
        }
        p += w;
        len -= (size_t)w;
    }
    return RW_OK;
}

int rw_file_write_atomic(const char *path, const void *data, size_t len)
{
    size_t n = strlen(path);
    char *tmp = malloc(n + 32);
    if (!tmp)
        return RW_ENOMEM;
    snprintf(tmp, n + 32, "%s.tmp.%ld", path, (long)getpid());
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        int e = errno;
        free(tmp);
        return RW_ERRNO(e);
    }
    int rc = write_full(fd, data, len);
    if (rc == RW_OK && fsync(fd) != 0)
        rc = RW_ERRNO(errno);
    if (close(fd) != 0 && rc == RW_OK)
        rc = RW_ERRNO(errno);
    if (rc == RW_OK && rename(tmp, path) != 0)
        rc = RW_ERRNO(errno);
    if (rc != RW_OK)
        unlink(tmp);
    free(tmp);
    return rc;
}

int rw_mkdir_p(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf)
        return RW_EINVAL;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0755) != 0 && errno != EEXIST)
                return RW_ERRNO(errno);
            buf[i] = c;
        }
    }
    struct stat st;
    if (stat(path, &st) != 0)
        return RW_ERRNO(errno);
    if (!S_ISDIR(st.st_mode))
        return RW_ERRNO(ENOTDIR);
    return RW_OK;
}

int rw_dir_check_writable(const char *dir, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    int rc = rw_mkdir_p(dir);
    if (rc != RW_OK) {
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot create output directory: %s", dir, rw_strerror(rc));
        return rc;
    }
    char probe[4200];
    if (snprintf(probe, sizeof probe, "%s/.write-test.tmp.%ld", dir, (long)getpid()) >=
        (int)sizeof probe) {
        if (err && errlen)
            snprintf(err, errlen, "%s: output directory name too long", dir);
        return RW_EINVAL;
    }
    int fd = open(probe, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0 || close(fd) != 0) {
        rc = RW_ERRNO(errno);
        if (fd >= 0)
            unlink(probe);
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot write in the output directory: %s", dir,
                     rw_strerror(rc));
        return rc;
    }
    if (unlink(probe) != 0) {
        rc = RW_ERRNO(errno);
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot remove files in the output directory: %s", dir,
                     rw_strerror(rc));
        return rc;
    }
    return RW_OK;
}

int rw_file_remove_stale_tmp(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int removed = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *t = strstr(e->d_name, ".tmp.");
        if (!t || t == e->d_name)
            continue;
        char *end;
        long pid = strtol(t + 5, &end, 10);
        if (*end || end == t + 5 || pid <= 0 || pid == (long)getpid())
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* that writer is alive (or not ours to judge) */
        char path[4096];
        if (snprintf(path, sizeof path, "%s/%s", dir, e->d_name) < (int)sizeof path &&
            unlink(path) == 0)
            removed++;
    }
    closedir(d);
    return removed;
}

void rw_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; s && *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}
