// rw_cv.cpp - the OpenCV shim's part the program uses (see rw_cv.h: PNG
// encoding, image reading) and the OpenCV frame source (rw_source_open_opencv
// in rw_source.h); the tools' part (optical flow, video writer) is
// rw_cv_tools.cpp, which shares this file's error and log helpers
// (rw_cv_shim.hpp). Every extern "C" entry point catches every exception;
// none escapes into C.
//
// Source: cv::VideoCapture with the FFmpeg backend for files (chosen
// explicitly: CAP_ANY would try GStreamer first on Debian, which fails
// noisily, and FFmpeg silently rescales an image sequence whose frames
// change size). Image sequences (printf patterns such as img_%04d.png) are
// read here with cv::imread, one file per frame: OpenCV's CAP_IMAGES only
// starts at 0 or 1 and takes the first digits of a plain name as the number
// (gimbal0_2000.jpg would be image 0). The first frame is decoded at open
// so width and height are known; video frames are delivered as packed BGR24
// from cv::Mats that are reused, so read() does not allocate once the sizes
// are settled.
//
// FFmpeg's log: OpenCV's FFmpeg backend logs through av_log, whose default
// callback prints "[mov,mp4,m4a,...] moov atom not found" on stderr beside
// our own one-line message. The shim installs its own callback (again
// after every open: OpenCV installs its own there when OPENCV_FFMPEG_DEBUG
// or OPENCV_FFMPEG_LOGLEVEL is set). It (a) passes FFmpeg's lines to rw_log
// at RW_LOG_DEBUG ("ffmpeg: mjpeg: overread 8"; shown with --verbose), and
// (b) counts the lines at error level or worse. cv::VideoCapture::read()
// returns false both at the end of a video and when decoding fails, so the
// count tells them apart: a video whose decoder ended after errors ends
// early or is corrupt (RW_ETRUNC), one whose decoder ended with no error
// is read to its end (RW_EEOF), whatever frame count the container states
// (a container's count is an estimate; MP4s holding fewer frames than
// they state are common). The count is process-wide, which suits
// ripwatch: one video is decoded at a time.
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <mutex>
#include <vector>

#include <dirent.h>
#include <sys/stat.h>

extern "C" {
#include <libavutil/log.h>

#include "rw_error.h"
#include "rw_frame.h"
#include "rw_log.h"
#include "rw_source.h"
}
#include "rw_cv.h"
#include "rw_cv_shim.hpp"

namespace
{

// printf into buf, then flatten to one line (OpenCV messages have newlines).
void vformat_line(char *buf, size_t len, const char *fmt, va_list ap)
{
    if (!buf || len == 0)
        return;
    std::vsnprintf(buf, len, fmt, ap);
    for (char *p = buf; *p; p++)
        if (*p == '\n' || *p == '\r')
            *p = ' ';
}

void format_line(char *buf, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vformat_line(buf, len, fmt, ap);
    va_end(ap);
}

// The short part of an OpenCV exception ("Assertion failed ... in cvtColor").
std::string cv_what(const cv::Exception &e)
{
    std::string s = e.err.empty() ? std::string(e.what()) : e.err;
    if (!e.func.empty())
        s += " in " + e.func;
    return s;
}

// ---- FFmpeg's log (see the top of the file) ----
std::atomic<long> g_av_errors{0}; // error-level lines so far, all threads
std::mutex g_av_mu;
char g_av_first[240]; // the first of them since av_mark(), under g_av_mu

// One line per thread: FFmpeg sends a line in pieces (the last ends with a
// newline), and its decoder threads log too.
thread_local char t_av_line[512];
thread_local size_t t_av_len, t_av_prefix;
thread_local int t_av_level;

void av_line_done()
{
    if (t_av_len == 0)
        return;
    t_av_line[t_av_len] = '\0';
    if (t_av_level <= AV_LOG_ERROR) {
        {
            std::lock_guard<std::mutex> lock(g_av_mu);
            if (!g_av_first[0]) {
                size_t k = std::min(t_av_len, sizeof g_av_first - 1);
                std::memcpy(g_av_first, t_av_line, k);
                g_av_first[k] = '\0';
            }
        }
        g_av_errors.fetch_add(1);
    }
    rw_log(RW_LOG_DEBUG, "ffmpeg: %s", t_av_line);
    t_av_len = 0;
}

void av_log_to_rw(void *avcl, int level, const char *fmt, va_list vl)
{
    // an informative line nobody will see: not even formatted
    if (level > AV_LOG_ERROR && (level > AV_LOG_INFO || !rw_log_enabled(RW_LOG_DEBUG)))
        return;
    if (t_av_len > 0 && level != t_av_level)
        av_line_done(); // a piece of another line: the one begun ends here
    bool first_piece = t_av_len == 0;
    if (first_piece) {
        // "mjpeg: overread 8": the context's name (a codec, a demuxer)
        // rather than FFmpeg's "[mjpeg @ 0x55d0c1e2] " (a parser without
        // its codec calls itself "NULL": left out)
        t_av_level = level;
        t_av_prefix = 0;
        const AVClass *avc = avcl ? *static_cast<const AVClass *const *>(avcl) : nullptr;
        const char *item = avc && avc->item_name ? avc->item_name(avcl) : nullptr;
        if (item && *item && std::strcmp(item, "NULL") != 0) {
            int k = std::snprintf(t_av_line, sizeof t_av_line, "%s: ", item);
            t_av_len = t_av_prefix = k > 0 && (size_t)k < sizeof t_av_line ? (size_t)k : 0;
        }
    }
    size_t room = sizeof t_av_line - t_av_len;
    if (room > 1) {
        int k = std::vsnprintf(t_av_line + t_av_len, room, fmt, vl);
        if (k > 0)
            t_av_len += (size_t)k < room ? (size_t)k : room - 1;
    }
    if (first_piece && t_av_prefix > 0 && t_av_len >= 2 * t_av_prefix &&
        std::memcmp(t_av_line, t_av_line + t_av_prefix, t_av_prefix) == 0) {
        // the message names its context itself ("mjpeg: unsupported ...")
        std::memmove(t_av_line, t_av_line + t_av_prefix, t_av_len - t_av_prefix);
        t_av_len -= t_av_prefix;
    }
    bool nl = false;
    while (t_av_len > 0 && (t_av_line[t_av_len - 1] == '\n' || t_av_line[t_av_len - 1] == '\r')) {
        t_av_len--;
        nl = true;
    }
    for (size_t i = 0; i < t_av_len; i++)
        if (t_av_line[i] == '\n' || t_av_line[i] == '\r')
            t_av_line[i] = ' ';
    if (nl && t_av_len > 0 && t_av_line[t_av_len - 1] == '.')
        t_av_len--; // a sentence's full stop: the line goes inside ours
    if (nl || t_av_len + 1 >= sizeof t_av_line)
        av_line_done();
}

// Decoding begins: forget the first error seen so far; returns the count.
long av_mark()
{
    std::lock_guard<std::mutex> lock(g_av_mu);
    g_av_first[0] = '\0';
    return g_av_errors.load();
}

long av_errors()
{
    return g_av_errors.load();
}

std::string av_first_error()
{
    std::lock_guard<std::mutex> lock(g_av_mu);
    return g_av_first;
}

} // namespace

// ---- what rw_cv_tools.cpp shares (rw_cv_shim.hpp) ----
namespace rw_cv_shim
{

thread_local char g_last_error[768];

int fail(int rc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vformat_line(g_last_error, sizeof g_last_error, fmt, ap);
    va_end(ap);
    return rc;
}

int current_exception_code(const char *label)
{
    try {
        throw;
    } catch (const cv::Exception &e) {
        return fail(RW_EIO, "%s: OpenCV error: %s", label, cv_what(e).c_str());
    } catch (const std::bad_alloc &) {
        return fail(RW_ENOMEM, "%s: out of memory", label);
    } catch (const std::exception &e) {
        return fail(RW_EIO, "%s: %s", label, e.what());
    } catch (...) {
        return fail(RW_EIO, "%s: unknown C++ exception", label);
    }
}

void install_av_log()
{
    av_log_set_callback(av_log_to_rw);
}

void quiet_opencv_logs()
{
    static const bool done = [] {
        if (!std::getenv("OPENCV_LOG_LEVEL"))
            cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
        return true;
    }();
    (void)done;
}

} // namespace rw_cv_shim

using namespace rw_cv_shim;

namespace
{

// An image-sequence pattern as CAP_IMAGES accepts it: one %[0][1-9](d|u).
struct seq_pattern {
    std::string prefix, suffix;
    bool zero = false;
    int width = 0;
};

// 1: path is a valid pattern (filled in), 0: no '%', -1: malformed, -2: the
// number is in a folder's name, not the file's.
int parse_pattern(const char *path, seq_pattern *p)
{
    const char *pct = std::strchr(path, '%');
    if (!pct)
        return 0;
    const char *q = pct + 1;
    if (*q == '0') {
        p->zero = true;
        q++;
    }
    if (*q >= '1' && *q <= '9') {
        p->width = *q - '0';
        q++;
    }
    if (*q != 'd' && *q != 'u')
        return -1;
    q++;
    if (std::strchr(q, '%'))
        return -1;
    if (std::strchr(q, '/'))
        return -2;
    p->prefix.assign(path, (size_t)(pct - path));
    p->suffix = q;
    return 1;
}

std::string pattern_name(const seq_pattern &p, long index)
{
    char num[32];
    std::snprintf(num, sizeof num, p.zero ? "%0*ld" : "%*ld", p.width, index);
    return p.prefix + num + p.suffix;
}

bool file_exists(const std::string &path)
{
    struct stat st;
    return stat(path.c_str(), &st) == 0;
}

// The folder of a pattern's files ("." when it names none).
std::string pattern_dir(const seq_pattern &p)
{
    size_t slash = p.prefix.rfind('/');
    if (slash == std::string::npos)
        return ".";
    return slash == 0 ? "/" : p.prefix.substr(0, slash);
}

// The first image of a sequence: the smallest number whose file is in the
// folder (listed once, so a sequence may start anywhere: ffmpeg's image2
// only tries start_number .. start_number + 4). A name counts when it is
// exactly what the pattern makes of its number (gimbal0_%04d.jpg takes
// gimbal0_2000.jpg, not gimbal0_200.jpg). 0 and *first, or an errno.
int find_first_image(const seq_pattern &p, long *first)
{
    std::string dir = pattern_dir(p);
    size_t slash = p.prefix.rfind('/');
    std::string base = slash == std::string::npos ? p.prefix : p.prefix.substr(slash + 1);
    DIR *d = opendir(dir.c_str());
    if (!d)
        return errno;
    long best = -1;
    struct dirent *e;
    while ((e = readdir(d)) != nullptr) {
        const char *name = e->d_name;
        if (std::strncmp(name, base.c_str(), base.size()) != 0)
            continue;
        const char *q = name + base.size();
        while (*q == ' ') // %4d pads with spaces
            q++;
        if (*q < '0' || *q > '9')
            continue;
        errno = 0;
        char *end;
        long k = std::strtol(q, &end, 10);
        if (errno || std::strcmp(end, p.suffix.c_str()) != 0 || (best >= 0 && k >= best))
            continue;
        std::string made = pattern_name(p, k);
        if (slash != std::string::npos)
            made.erase(0, slash + 1);
        if (made == name)
            best = k;
    }
    closedir(d);
    if (best < 0)
        return ENOENT;
    *first = best;
    return 0;
}

struct cv_source {
    cv::VideoCapture cap;
    cv::Mat raw;          // as decoded
    cv::Mat conv8;        // 16-bit images scaled to 8 bits
    cv::Mat bgr;          // converted / made continuous
    bool pending = false; // raw holds the frame decoded at open
    bool is_seq = false;
    long decoded = 0; // frames taken from the capture so far
    int sticky = 0;   // EOF or fatal error, returned again
    // image sequence: the pattern, the first number, the images at open
    seq_pattern pat;
    long seq_first = 0, seq_count = 0;
    // video: FFmpeg's error count when decoding began and when last looked
    // at, the frame being read at the first error and its text
    long av_base = 0, av_seen = 0, av_first_frame = 0;
    std::string av_first;
};

// FFmpeg errors logged since the last look: the first is remembered with the
// frame number n being read.
void note_av_errors(cv_source *s, long n)
{
    long e = av_errors();
    if (e == s->av_seen)
        return;
    if (s->av_seen == s->av_base) {
        s->av_first_frame = n;
        s->av_first = av_first_error();
    }
    s->av_seen = e;
}

// The next image of a sequence into s->raw (frame number n, 1-based).
int seq_read(cv_source *s, rw_source *src, long n)
{
    if (n > s->seq_count) {
        format_line(src->err, sizeof src->err,
                    "%s: end of the image sequence after %ld images (%s is not there)", src->name,
                    s->seq_count, pattern_name(s->pat, s->seq_first + s->seq_count).c_str());
        return RW_EEOF;
    }
    std::string f = pattern_name(s->pat, s->seq_first + n - 1);
    s->raw = cv::imread(f, cv::IMREAD_UNCHANGED);
    if (!s->raw.empty())
        return RW_OK;
    if (!file_exists(f)) {
        format_line(src->err, sizeof src->err,
                    "%s: frame %ld: %s is missing (it was there when the sequence was opened)",
                    src->name, n, f.c_str());
        return RW_ETRUNC;
    }
    format_line(src->err, sizeof src->err,
                "%s: frame %ld: %s cannot be read as an image (corrupt or an unknown format)",
                src->name, n, f.c_str());
    return RW_EFORMAT;
}

// Bring raw to continuous 8-bit BGR; *view points at raw or bgr.
int to_bgr(cv_source *s, const cv::Mat **view, char *err, size_t errlen, const char *name, long n)
{
    const cv::Mat *m = &s->raw;
    if (m->depth() == CV_16U) {
        m->convertTo(s->conv8, CV_8U, 1.0 / 257.0);
        m = &s->conv8;
    } else if (m->depth() != CV_8U) {
        format_line(err, errlen, "%s: frame %ld: unsupported pixel type (depth %d, %d channels)",
                    name, n, m->depth(), m->channels());
        return RW_EUNSUP;
    }
    switch (m->channels()) {
    case 3:
        if (m->isContinuous()) {
            *view = m;
            return RW_OK;
        }
        m->copyTo(s->bgr);
        break;
    case 1:
        cv::cvtColor(*m, s->bgr, cv::COLOR_GRAY2BGR);
        break;
    case 4:
        cv::cvtColor(*m, s->bgr, cv::COLOR_BGRA2BGR);
        break;
    default:
        format_line(err, errlen, "%s: frame %ld: unsupported pixel type (%d channels)", name, n,
                    m->channels());
        return RW_EUNSUP;
    }
    *view = &s->bgr;
    return RW_OK;
}

} // namespace

extern "C" {

static int cv_read(rw_source *src, rw_frame *out)
{
    cv_source *s = static_cast<cv_source *>(src->impl);
    if (s->sticky)
        return s->sticky;
    long n = s->decoded + 1;
    try {
        if (s->pending) {
            s->pending = false;
        } else if (s->is_seq) {
            int rc = seq_read(s, src, n);
            if (rc != RW_OK)
                return s->sticky = rc;
        } else if (!s->cap.read(s->raw) || s->raw.empty()) {
            // the decoder has ended: cleanly, or after errors (see the top)
            note_av_errors(s, n);
            long ne = s->av_seen - s->av_base;
            if (ne > 0) {
                format_line(src->err, sizeof src->err,
                            "%s: frame %ld: video ends early or is corrupt (FFmpeg: %s; %ld "
                            "decoder error%s, %ld frames decoded)",
                            src->name, s->av_first_frame, s->av_first.c_str(), ne,
                            ne == 1 ? "" : "s", s->decoded);
                return s->sticky = RW_ETRUNC;
            }
            format_line(src->err, sizeof src->err, "%s: end of video after %ld frames", src->name,
                        s->decoded);
            return s->sticky = RW_EEOF;
        } else {
            note_av_errors(s, n);
        }
        s->decoded++;
        const cv::Mat *v = nullptr;
        int rc = to_bgr(s, &v, src->err, sizeof src->err, src->name, n);
        if (rc != RW_OK)
            return s->sticky = rc;
        if (v->cols != src->width || v->rows != src->height) {
            // not sticky: a caller may skip the frame and go on
            format_line(src->err, sizeof src->err,
                        "%s: frame %ld: size changed from %dx%d to %dx%d", src->name, n, src->width,
                        src->height, v->cols, v->rows);
            return RW_ESIZE;
        }
        std::memset(out, 0, sizeof *out);
        out->fmt = RW_PIX_BGR24;
        out->width = v->cols;
        out->height = v->rows;
        out->plane[0] = v->data;
        out->stride[0] = (int)v->step[0];
        out->full_range = 1;
        return RW_OK;
    } catch (const cv::Exception &e) {
        format_line(src->err, sizeof src->err, "%s: frame %ld: OpenCV error: %s", src->name, n,
                    cv_what(e).c_str());
        return s->sticky = RW_EIO;
    } catch (const std::bad_alloc &) {
        format_line(src->err, sizeof src->err, "%s: frame %ld: out of memory", src->name, n);
        return s->sticky = RW_ENOMEM;
    } catch (const std::exception &e) {
        format_line(src->err, sizeof src->err, "%s: frame %ld: %s", src->name, n, e.what());
        return s->sticky = RW_EIO;
    } catch (...) {
        format_line(src->err, sizeof src->err, "%s: frame %ld: unknown C++ exception", src->name,
                    n);
        return s->sticky = RW_EIO;
    }
}

static void cv_close(rw_source *src)
{
    if (!src)
        return;
    try {
        delete static_cast<cv_source *>(src->impl);
    } catch (...) {
        // a destructor that throws: nothing sensible left to do
    }
    std::free(src);
}

static const rw_source_ops cv_ops = {"opencv", cv_read, cv_close};

int rw_source_open_opencv(rw_source **out, const char *path, long start_number, char *err,
                          size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out)
        return RW_EINVAL;
    *out = nullptr;
    if (!path || !*path) {
        format_line(err, errlen, "opencv: no path given");
        return RW_EINVAL;
    }
    rw_source *src = nullptr;
    try {
        quiet_opencv_logs();
        seq_pattern pat;
        int is_pat = parse_pattern(path, &pat);
        bool is_url = std::strstr(path, "://") != nullptr;
        if (is_pat == -2) {
            format_line(err, errlen,
                        "%s: bad image sequence pattern (the number must be in the file's name, "
                        "not a folder's)",
                        path);
            return RW_EINVAL;
        }
        if (is_pat < 0) {
            format_line(err, errlen,
                        "%s: bad image sequence pattern (use one %%d, %%04d or similar, e.g. "
                        "img_%%04d.png)",
                        path);
            return RW_EINVAL;
        }
        long first = start_number;
        if (is_pat > 0 && first < 0) {
            int e = find_first_image(pat, &first);
            if (e == ENOENT && file_exists(pattern_dir(pat))) {
                format_line(err, errlen, "%s: no such file (no file in %s matches it)", path,
                            pattern_dir(pat).c_str());
                return RW_ERRNO(ENOENT);
            }
            if (e) {
                format_line(err, errlen, "%s: no such file (folder %s: %s)", path,
                            pattern_dir(pat).c_str(), std::strerror(e));
                return RW_ERRNO(e);
            }
        } else if (is_pat > 0) {
            std::string f = pattern_name(pat, first);
            if (!file_exists(f)) {
                format_line(err, errlen, "%s: no such file: %s (start number %ld)", path, f.c_str(),
                            first);
                return RW_ERRNO(ENOENT);
            }
        } else if (!is_url) { // URLs (rtsp://...) go to OpenCV unchecked
            struct stat st;
            if (stat(path, &st) != 0) {
                int e = errno;
                if (e == ENOENT)
                    format_line(err, errlen, "%s: no such file", path);
                else
                    format_line(err, errlen, "%s: %s", path, std::strerror(e));
                return RW_ERRNO(e);
            }
            if (S_ISDIR(st.st_mode)) {
                format_line(err, errlen, "%s: is a directory, not a video", path);
                return RW_ERRNO(EISDIR);
            }
        }

        src = static_cast<rw_source *>(std::calloc(1, sizeof *src));
        if (!src) {
            format_line(err, errlen, "%s: out of memory", path);
            return RW_ENOMEM;
        }
        cv_source *s = new cv_source;
        src->ops = &cv_ops;
        src->impl = s;
        std::snprintf(src->name, sizeof src->name, "%s", path);
        s->is_seq = is_pat > 0;

        if (s->is_seq) {
            // the sequence: from the first number while the files follow on
            s->pat = pat;
            s->seq_first = first;
            while (s->seq_count < LONG_MAX - first &&
                   file_exists(pattern_name(pat, first + s->seq_count)))
                s->seq_count++;
            src->sequence = 1;
            src->start_number = first;
            src->fps = 0; // an image sequence has no rate of its own
            src->frames_expected = s->seq_count;
            int rc = seq_read(s, src, 1);
            if (rc != RW_OK) {
                format_line(err, errlen, "%s", src->err);
                cv_close(src);
                return rc == RW_EEOF ? RW_EFORMAT : rc;
            }
        } else {
            int api = cv::CAP_ANY;
            if (cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
                api = cv::CAP_FFMPEG;
            install_av_log();
            bool opened = s->cap.open(path, api) && s->cap.isOpened();
            install_av_log(); // OpenCV may have put its own back
            if (!opened) {
                format_line(err, errlen, "%s: cannot open as video (OpenCV could not decode it)",
                            path);
                cv_close(src);
                return RW_EFORMAT;
            }

            double fps = s->cap.get(cv::CAP_PROP_FPS);
            src->fps = (!std::isfinite(fps) || fps <= 0 || fps > 1000) ? 0.0 : fps;
            double count = s->cap.get(cv::CAP_PROP_FRAME_COUNT);
            src->frames_expected = (!std::isfinite(count) || count < 1 || count > 1e12)
                                       ? -1
                                       : (long)std::llround(count);
            s->av_base = s->av_seen = av_mark();
            bool got = s->cap.read(s->raw) && !s->raw.empty();
            note_av_errors(s, 1);
            if (!got) {
                if (s->av_seen > s->av_base)
                    format_line(err, errlen, "%s: no frame could be decoded (FFmpeg: %s)", path,
                                s->av_first.c_str());
                else
                    format_line(err, errlen, "%s: no frame could be decoded", path);
                cv_close(src);
                return RW_EFORMAT;
            }
        }
        const cv::Mat *v = nullptr;
        int rc = to_bgr(s, &v, err, errlen, path, 1);
        if (rc != RW_OK) {
            cv_close(src);
            return rc;
        }
        src->width = v->cols;
        src->height = v->rows;
        s->pending = true;
        *out = src;
        return RW_OK;
    } catch (const cv::Exception &e) {
        format_line(err, errlen, "%s: OpenCV error: %s", path, cv_what(e).c_str());
    } catch (const std::bad_alloc &) {
        format_line(err, errlen, "%s: out of memory", path);
        cv_close(src); // src->impl is s or still NULL: both fine
        return RW_ENOMEM;
    } catch (const std::exception &e) {
        format_line(err, errlen, "%s: %s", path, e.what());
    } catch (...) {
        format_line(err, errlen, "%s: unknown C++ exception", path);
    }
    cv_close(src);
    return RW_EIO;
}

const char *rw_cv_last_error(void)
{
    return g_last_error;
}

int rw_cv_encode_png(const uint8_t *pix, int w, int h, int channels, uint8_t **out, size_t *outlen)
{
    g_last_error[0] = '\0';
    if (out)
        *out = nullptr;
    if (outlen)
        *outlen = 0;
    if (!pix || !out || !outlen || w <= 0 || h <= 0 || (channels != 1 && channels != 3))
        return fail(RW_EINVAL, "png encode: bad arguments (%dx%d, %d channels)", w, h, channels);
    try {
        cv::Mat in(h, w, CV_8UC(channels), const_cast<uint8_t *>(pix));
        cv::Mat bgr;
        if (channels == 3)
            cv::cvtColor(in, bgr, cv::COLOR_RGB2BGR);
        else
            bgr = in;
        std::vector<uchar> buf;
        if (!cv::imencode(".png", bgr, buf) || buf.empty())
            return fail(RW_EIO, "png encode: OpenCV could not encode a %dx%d image", w, h);
        uint8_t *p = static_cast<uint8_t *>(std::malloc(buf.size()));
        if (!p)
            return fail(RW_ENOMEM, "png encode: out of memory");
        std::memcpy(p, buf.data(), buf.size());
        *out = p;
        *outlen = buf.size();
        return RW_OK;
    } catch (...) {
        return current_exception_code("png encode");
    }
}

int rw_cv_read_image(const char *path, int want_channels, uint8_t **pix, int *w, int *h)
{
    g_last_error[0] = '\0';
    if (pix)
        *pix = nullptr;
    if (!path || !pix || !w || !h || (want_channels != 1 && want_channels != 3))
        return fail(RW_EINVAL, "read image: bad arguments");
    try {
        quiet_opencv_logs();
        struct stat st;
        if (stat(path, &st) != 0) {
            int e = errno;
            if (e == ENOENT)
                return fail(RW_ERRNO(e), "%s: no such file", path);
            return fail(RW_ERRNO(e), "%s: %s", path, std::strerror(e));
        }
        cv::Mat img =
            cv::imread(path, want_channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
        if (img.empty())
            return fail(RW_EFORMAT, "%s: cannot read as an image (unknown format or corrupt)",
                        path);
        cv::Mat px;
        if (want_channels == 3)
            cv::cvtColor(img, px, cv::COLOR_BGR2RGB);
        else
            px = img;
        size_t row = (size_t)px.cols * (size_t)want_channels;
        uint8_t *p = static_cast<uint8_t *>(std::malloc(row * (size_t)px.rows));
        if (!p)
            return fail(RW_ENOMEM, "%s: out of memory", path);
        for (int y = 0; y < px.rows; y++)
            std::memcpy(p + row * (size_t)y, px.ptr(y), row);
        *pix = p;
        *w = px.cols;
        *h = px.rows;
        return RW_OK;
    } catch (...) {
        return current_exception_code(path);
    }
}

} // extern "C"
