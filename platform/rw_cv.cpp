// rw_cv.cpp - the OpenCV shim (see rw_cv.h) and the OpenCV frame source
// (rw_source_open_opencv in rw_source.h): the only C++ in ripwatch. Every
// extern "C" entry point catches every exception; none escapes into C.
//
// Source: cv::VideoCapture with the FFmpeg backend for files (chosen
// explicitly: CAP_ANY would try GStreamer first on Debian, which fails
// noisily, and FFmpeg silently rescales an image sequence whose frames
// change size), CAP_IMAGES for printf patterns such as img_%04d.png. The
// first frame is decoded at open so width and height are known; frames are
// delivered as packed BGR24 from cv::Mats that are reused, so read() does
// not allocate once the sizes are settled.
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <memory>
#include <vector>

#include <sys/stat.h>

extern "C" {
#include "rw_error.h"
#include "rw_frame.h"
#include "rw_source.h"
}
#include "rw_cv.h"

namespace {

thread_local char g_last_error[768];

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

// Record the message for rw_cv_last_error() and return rc.
int fail(int rc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vformat_line(g_last_error, sizeof g_last_error, fmt, ap);
    va_end(ap);
    return rc;
}

// The short part of an OpenCV exception ("Assertion failed ... in cvtColor").
std::string cv_what(const cv::Exception &e)
{
    std::string s = e.err.empty() ? std::string(e.what()) : e.err;
    if (!e.func.empty())
        s += " in " + e.func;
    return s;
}

// Called inside a catch (...): turn the exception in flight into a code
// and a message for rw_cv_last_error() (the Lippincott idiom: one catch
// list for all the shim functions).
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

void quiet_opencv_logs()
{
    static const bool done = [] {
        if (!std::getenv("OPENCV_LOG_LEVEL"))
            cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
        return true;
    }();
    (void)done;
}

// An image-sequence pattern as CAP_IMAGES accepts it: one %[0][1-9](d|u).
struct seq_pattern {
    std::string prefix, suffix;
    bool zero = false;
    int width = 0;
};

// 1: path is a valid pattern (filled in), 0: no '%', -1: malformed.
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
    p->prefix.assign(path, (size_t)(pct - path));
    p->suffix = q;
    return 1;
}

std::string pattern_name(const seq_pattern &p, int index)
{
    char num[32];
    std::snprintf(num, sizeof num, p.zero ? "%0*d" : "%*d", p.width, index);
    return p.prefix + num + p.suffix;
}

bool file_exists(const std::string &path)
{
    struct stat st;
    return stat(path.c_str(), &st) == 0;
}

struct cv_source {
    cv::VideoCapture cap;
    cv::Mat raw;     // as decoded
    cv::Mat conv8;   // 16-bit images scaled to 8 bits
    cv::Mat bgr;     // converted / made continuous
    bool pending = false; // raw holds the frame decoded at open
    bool is_seq = false;
    long decoded = 0;     // frames taken from the capture so far
    int sticky = 0;       // EOF or fatal error, returned again
};

// Bring raw to continuous 8-bit BGR; *view points at raw or bgr.
int to_bgr(cv_source *s, const cv::Mat **view, char *err, size_t errlen, const char *name,
           long n)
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
    case 1: cv::cvtColor(*m, s->bgr, cv::COLOR_GRAY2BGR); break;
    case 4: cv::cvtColor(*m, s->bgr, cv::COLOR_BGRA2BGR); break;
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
        } else if (!s->cap.read(s->raw) || s->raw.empty()) {
            long m = src->frames_expected;
            if (s->decoded == 0) {
                format_line(src->err, sizeof src->err, "%s: no frame could be decoded",
                            src->name);
                return s->sticky = RW_EFORMAT;
            }
            if (m > 0 && s->decoded < m - 1) { // container counts are approximate: 1 frame slack
                if (s->is_seq)
                    format_line(src->err, sizeof src->err,
                                "%s: frame %ld: image missing or unreadable (read %ld of %ld "
                                "images)",
                                src->name, n, s->decoded, m);
                else
                    format_line(src->err, sizeof src->err,
                                "%s: frame %ld: video ends early or is corrupt (decoded %ld of "
                                "%ld frames)",
                                src->name, n, s->decoded, m);
                return s->sticky = RW_ETRUNC;
            }
            format_line(src->err, sizeof src->err, "%s: end of video after %ld frames",
                        src->name, s->decoded);
            return s->sticky = RW_EEOF;
        }
        s->decoded++;
        const cv::Mat *v = nullptr;
        int rc = to_bgr(s, &v, src->err, sizeof src->err, src->name, n);
        if (rc != RW_OK)
            return s->sticky = rc;
        if (v->cols != src->width || v->rows != src->height) {
            // not sticky: a caller may skip the frame and go on
            format_line(src->err, sizeof src->err, "%s: frame %ld: size changed from %dx%d to %dx%d",
                        src->name, n, src->width, src->height, v->cols, v->rows);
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

int rw_source_open_opencv(rw_source **out, const char *path, char *err, size_t errlen)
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
        if (is_pat < 0) {
            format_line(err, errlen,
                        "%s: bad image sequence pattern (use one %%d, %%04d or similar, e.g. "
                        "img_%%04d.png)",
                        path);
            return RW_EINVAL;
        }
        if (is_pat > 0) {
            // CAP_IMAGES starts at index 0 or, failing that, 1
            std::string f0 = pattern_name(pat, 0), f1 = pattern_name(pat, 1);
            if (!file_exists(f0) && !file_exists(f1)) {
                format_line(err, errlen, "%s: no such file (neither %s nor %s exists)", path,
                            f0.c_str(), f1.c_str());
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

        int api = cv::CAP_ANY;
        if (s->is_seq)
            api = cv::CAP_IMAGES;
        else if (cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
            api = cv::CAP_FFMPEG;
        if (!s->cap.open(path, api) || !s->cap.isOpened()) {
            format_line(err, errlen, "%s: cannot open as video (OpenCV could not decode it)",
                        path);
            cv_close(src);
            return RW_EFORMAT;
        }

        double fps = s->cap.get(cv::CAP_PROP_FPS);
        // CAP_IMAGES reports a made-up 1 fps: an image sequence has no rate
        src->fps = (s->is_seq || !std::isfinite(fps) || fps <= 0 || fps > 1000) ? 0.0 : fps;
        double count = s->cap.get(cv::CAP_PROP_FRAME_COUNT);
        src->frames_expected =
            (!std::isfinite(count) || count < 1 || count > 1e12) ? -1 : (long)std::llround(count);

        if (!s->cap.read(s->raw) || s->raw.empty()) {
            format_line(err, errlen, "%s: no frame could be decoded", path);
            cv_close(src);
            return RW_EFORMAT;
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

int rw_cv_encode_png(const uint8_t *pix, int w, int h, int channels, uint8_t **out,
                     size_t *outlen)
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
    }
    catch (...) {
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
        cv::Mat img = cv::imread(path, want_channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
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
    }
    catch (...) {
        return current_exception_code(path);
    }
}

int rw_cv_farneback(const uint8_t *prev, const uint8_t *next, int w, int h, float *flow)
{
    g_last_error[0] = '\0';
    if (!prev || !next || !flow || w <= 0 || h <= 0)
        return fail(RW_EINVAL, "farneback: bad arguments (%dx%d)", w, h);
    try {
        cv::Mat a(h, w, CV_8UC1, const_cast<uint8_t *>(prev));
        cv::Mat b(h, w, CV_8UC1, const_cast<uint8_t *>(next));
        cv::Mat dst(h, w, CV_32FC2, flow);
        cv::Mat f = dst;
        cv::calcOpticalFlowFarneback(a, b, f, 0.5, 3, 15, 3, 5, 1.2, 0);
        if (f.data != dst.data) // OpenCV chose to reallocate: copy into the caller's buffer
            f.copyTo(dst);
        return RW_OK;
    }
    catch (...) {
        return current_exception_code("farneback");
    }
}

int rw_cv_dis(const uint8_t *prev, const uint8_t *next, int w, int h, int preset, float *flow)
{
    g_last_error[0] = '\0';
    if (!prev || !next || !flow || w <= 0 || h <= 0 || preset < 0 || preset > 2)
        return fail(RW_EINVAL, "dis: bad arguments (%dx%d, preset %d)", w, h, preset);
    try {
        static const int presets[3] = {cv::DISOpticalFlow::PRESET_ULTRAFAST,
                                       cv::DISOpticalFlow::PRESET_FAST,
                                       cv::DISOpticalFlow::PRESET_MEDIUM};
        thread_local cv::Ptr<cv::DISOpticalFlow> dis[3];
        if (!dis[preset])
            dis[preset] = cv::DISOpticalFlow::create(presets[preset]);
        cv::Mat a(h, w, CV_8UC1, const_cast<uint8_t *>(prev));
        cv::Mat b(h, w, CV_8UC1, const_cast<uint8_t *>(next));
        cv::Mat dst(h, w, CV_32FC2, flow);
        /* DIS reads a flow of the right size and type as its initial
         * estimate: garbage in the caller's buffer made it read out of
         * bounds (a malloc'd buffer crashed tests/test_flow.c), so zero it */
        dst.setTo(cv::Scalar::all(0));
        cv::Mat f = dst;
        dis[preset]->calc(a, b, f);
        if (f.data != dst.data)
            f.copyTo(dst);
        return RW_OK;
    }
    catch (...) {
        return current_exception_code("dis");
    }
}

int rw_cv_set_threads(int n)
{
    g_last_error[0] = '\0';
    try {
        cv::setNumThreads(n);
        return RW_OK;
    }
    catch (...) {
        return current_exception_code("set threads");
    }
}

void rw_cv_test_pattern(uint8_t *bgr, int w, int h, int index)
{
    if (!bgr || w <= 0 || h <= 0)
        return;
    uint8_t r = (uint8_t)((40 + 23 * (index < 0 ? 0 : index)) % 256);
    for (int y = 0; y < h; y++) {
        uint8_t g = (uint8_t)(h > 1 ? y * 255 / (h - 1) : 0);
        for (int x = 0; x < w; x++) {
            uint8_t *p = bgr + ((size_t)y * (size_t)w + (size_t)x) * 3;
            p[0] = (uint8_t)(w > 1 ? x * 255 / (w - 1) : 0);
            p[1] = g;
            p[2] = r;
        }
    }
}

struct rw_cv_writer {
    cv::VideoWriter vw;
    std::string path;
    int w, h;
    /* the frame handed to FFmpeg, with slack after it: swscale's SIMD
     * converters read up to 16 bytes past the last pixel (valgrind saw the
     * over-read on an exact-size caller buffer) */
    std::vector<uint8_t> padded;
};

int rw_cv_writer_open(rw_cv_writer **out, const char *path, int w, int h, double fps)
{
    g_last_error[0] = '\0';
    if (!out || !path || w < 2 || h < 2 || !(fps > 0))
        return fail(RW_EINVAL, "video writer: bad arguments");
    *out = nullptr;
    try {
        quiet_opencv_logs();
        std::unique_ptr<rw_cv_writer> wr(new rw_cv_writer);
        wr->path = path;
        wr->w = w;
        wr->h = h;
        const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
        bool ok = false;
        if (cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
            ok = wr->vw.open(path, cv::CAP_FFMPEG, fourcc, fps, cv::Size(w, h), true);
        if (!ok)
            ok = wr->vw.open(path, cv::CAP_OPENCV_MJPEG, fourcc, fps, cv::Size(w, h), true);
        if (!ok)
            return fail(RW_EIO, "%s: cv::VideoWriter cannot write MJPG/AVI here", path);
        *out = wr.release();
        return RW_OK;
    }
    catch (...) {
        return current_exception_code(path);
    }
}

int rw_cv_writer_frame(rw_cv_writer *wr, const uint8_t *bgr)
{
    g_last_error[0] = '\0';
    if (!wr || !bgr)
        return fail(RW_EINVAL, "video writer: bad arguments");
    try {
        size_t n = (size_t)wr->w * (size_t)wr->h * 3;
        wr->padded.resize(n + 64);
        memcpy(wr->padded.data(), bgr, n);
        cv::Mat m(wr->h, wr->w, CV_8UC3, wr->padded.data());
        wr->vw.write(m);
        return RW_OK;
    }
    catch (...) {
        return current_exception_code(wr->path.c_str());
    }
}

int rw_cv_writer_close(rw_cv_writer *wr)
{
    g_last_error[0] = '\0';
    if (!wr)
        return RW_OK;
    int rc = RW_OK;
    try {
        wr->vw.release();
        struct stat st;
        if (stat(wr->path.c_str(), &st) != 0 || st.st_size == 0)
            rc = fail(RW_EIO, "%s: cv::VideoWriter wrote nothing", wr->path.c_str());
    }
    catch (...) {
        rc = current_exception_code(wr->path.c_str());
    }
    delete wr;
    return rc;
}

int rw_cv_write_test_video(const char *path, int w, int h, int nframes, double fps)
{
    if (nframes < 1)
        return fail(RW_EINVAL, "test video: bad arguments");
    rw_cv_writer *wr;
    int rc = rw_cv_writer_open(&wr, path, w, h, fps);
    if (rc != RW_OK)
        return rc;
    std::vector<uint8_t> buf((size_t)w * (size_t)h * 3);
    for (int i = 0; i < nframes && rc == RW_OK; i++) {
        rw_cv_test_pattern(buf.data(), w, h, i);
        rc = rw_cv_writer_frame(wr, buf.data());
    }
    int rc2 = rw_cv_writer_close(wr);
    return rc != RW_OK ? rc : rc2;
}

} // extern "C"
