/* y4mloop.c - a long Y4M stream made of looped clips, for the soak test
 * (tests/soak/soak.sh): ripwatch run reads it on standard input.
 *
 *   y4mloop CLIP:FRAMES [CLIP:FRAMES]... [--fps F] [--first-after S] [--hold]
 *
 * Writes the first clip's header, then for each argument FRAMES frames of
 * CLIP, looping over its frames (every clip must have the same header).
 * With --fps, frame k is written no earlier than k / F seconds after the
 * first (an absolute CLOCK_MONOTONIC schedule, so a slow reader does not
 * make the stream drift): a camera delivering at its frame rate, for tests
 * whose peers act on the wall clock (tests/e2e/mavlink.sh). Without it the
 * frames go as fast as the reader takes them.
 * With --first-after, the header goes at once and the first frame no
 * earlier than S seconds after it, the schedule of --fps following from
 * there: a camera slow to deliver its first frame.
 * With --hold the stream stays open after the last frame until SIGTERM or
 * SIGINT (so the reader can be measured idle before it sees the end).
 * Clips are 4:2:0 Y4M files with plain "FRAME" markers, as ripwatch-synth
 * writes them; each is read into memory once. Exit 0, or 1 with a line. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef struct {
    char *data;
    size_t head_len, frame_len, nframes;
} clip;

static int load(const char *path, clip *c)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "y4mloop: %s: %s\n", path, strerror(errno));
        return -1;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    c->data = malloc((size_t)n + 1);
    if (!c->data || fread(c->data, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "y4mloop: %s: cannot read\n", path);
        fclose(f);
        return -1;
    }
    fclose(f);
    c->data[n] = '\0';
    char *nl = memchr(c->data, '\n', (size_t)n);
    const char *W = strstr(c->data, " W"), *H = strstr(c->data, " H");
    if (!nl || !W || !H || W > nl || H > nl || strncmp(c->data, "YUV4MPEG2 ", 10)) {
        fprintf(stderr, "y4mloop: %s: not a Y4M file\n", path);
        return -1;
    }
    long w = strtol(W + 2, NULL, 10), h = strtol(H + 2, NULL, 10);
    c->head_len = (size_t)(nl - c->data) + 1;
    c->frame_len = 6 + (size_t)(w * h) + 2 * (size_t)(((w + 1) / 2) * ((h + 1) / 2));
    c->nframes = ((size_t)n - c->head_len) / c->frame_len;
    if (c->nframes == 0 || memcmp(c->data + c->head_len, "FRAME\n", 6)) {
        fprintf(stderr, "y4mloop: %s: no 4:2:0 frames with plain FRAME markers\n", path);
        return -1;
    }
    return 0;
}

static int put(const char *p, size_t n)
{
    while (n > 0) {
        ssize_t w = write(1, p, n);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return -1; /* the reader is gone: stop quietly */
        }
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

/* Sleeps until T0 + DT seconds on CLOCK_MONOTONIC. */
static void wait_until(const struct timespec *t0, double dt)
{
    double at = (double)t0->tv_sec + t0->tv_nsec * 1e-9 + dt;
    struct timespec ts;
    ts.tv_sec = (time_t)at;
    ts.tv_nsec = (long)((at - (double)ts.tv_sec) * 1e9);
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

static void on_term(int sig)
{
    (void)sig;
    _exit(0);
}

int main(int argc, char **argv)
{
    int hold = 0, nseg = 0;
    double fps = 0, after = 0;
    clip c[16];
    long frames[16];
    signal(SIGPIPE, SIG_IGN);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--hold")) {
            hold = 1;
            continue;
        }
        if (!strcmp(argv[i], "--fps") && i + 1 < argc) {
            char *end;
            fps = strtod(argv[++i], &end);
            if (*end || !(fps > 0 && fps <= 1000)) {
                fprintf(stderr, "y4mloop: --fps %s: not a frame rate in (0, 1000]\n", argv[i]);
                return 2;
            }
            continue;
        }
        if (!strcmp(argv[i], "--first-after") && i + 1 < argc) {
            char *end;
            after = strtod(argv[++i], &end);
            if (*end || !(after >= 0 && after <= 3600)) {
                fprintf(stderr, "y4mloop: --first-after %s: not a time in [0, 3600] s\n", argv[i]);
                return 2;
            }
            continue;
        }
        char *colon = strrchr(argv[i], ':');
        if (!colon || nseg == 16) {
            fprintf(stderr, "usage: y4mloop CLIP:FRAMES [CLIP:FRAMES]... [--fps F] [--first-after "
                            "S] [--hold]\n");
            return 2;
        }
        *colon = '\0';
        frames[nseg] = strtol(colon + 1, NULL, 10);
        if (load(argv[i], &c[nseg]) != 0)
            return 1;
        if (c[nseg].head_len != c[0].head_len || memcmp(c[nseg].data, c[0].data, c[0].head_len)) {
            fprintf(stderr, "y4mloop: %s: header differs from the first clip's\n", argv[i]);
            return 1;
        }
        nseg++;
    }
    if (nseg == 0) {
        fprintf(
            stderr,
            "usage: y4mloop CLIP:FRAMES [CLIP:FRAMES]... [--fps F] [--first-after S] [--hold]\n");
        return 2;
    }
    if (put(c[0].data, c[0].head_len))
        return 0;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    long sent = 0;
    for (int s = 0; s < nseg; s++) {
        for (long k = 0; k < frames[s]; k++, sent++) {
            if (fps > 0 || (after > 0 && sent == 0))
                wait_until(&t0, after + (fps > 0 ? (double)sent / fps : 0));
            const char *f =
                c[s].data + c[s].head_len + (size_t)(k % (long)c[s].nframes) * c[s].frame_len;
            if (put(f, c[s].frame_len))
                return 0;
        }
    }
    if (hold) {
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_term;
        sigaction(SIGTERM, &sa, NULL);
        sigaction(SIGINT, &sa, NULL);
        for (;;)
            pause();
    }
    return 0;
}
