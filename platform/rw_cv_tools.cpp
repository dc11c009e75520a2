// rw_cv_tools.cpp - the OpenCV shim's part for the tools and tests (see
// rw_cv_tools.h): OpenCV's Farneback and DIS optical flow, its thread
// count, the Motion-JPEG writer and its test pattern. Built into
// libripwatch_tools.a with OpenCV's video module, so the program does not
// link that module. The error and log helpers are rw_cv.cpp's
// (rw_cv_shim.hpp). Every extern "C" entry point catches every exception;
// none escapes into C.
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <sys/stat.h>

extern "C" {
#include "rw_error.h"
}
#include "rw_cv_shim.hpp"
#include "rw_cv_tools.h"

using namespace rw_cv_shim;

extern "C" {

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
    } catch (...) {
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
    } catch (...) {
        return current_exception_code("dis");
    }
}

int rw_cv_set_threads(int n)
{
    g_last_error[0] = '\0';
    try {
        cv::setNumThreads(n);
        return RW_OK;
    } catch (...) {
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
        install_av_log();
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
        install_av_log();
        if (!ok)
            return fail(RW_EIO, "%s: cv::VideoWriter cannot write MJPG/AVI here", path);
        *out = wr.release();
        return RW_OK;
    } catch (...) {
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
    } catch (...) {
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
    } catch (...) {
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
