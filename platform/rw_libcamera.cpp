// rw_libcamera.cpp - libcamera frame source behind a C interface (see
// rw_libcamera.h). The only libcamera code in ripwatch; no exception leaves
// this file.
#include "rw_libcamera.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

extern "C" {
#include "rw_error.h"
}

#if RW_HAVE_LIBCAMERA

#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/libcamera.h>

namespace
{

using namespace libcamera;

struct LcCam {
    std::unique_ptr<CameraManager> cm;
    std::shared_ptr<Camera> cam;
    std::unique_ptr<CameraConfiguration> config;
    std::unique_ptr<FrameBufferAllocator> alloc;
    std::vector<std::unique_ptr<Request>> requests;
    Stream *stream = nullptr;
    std::map<int, std::pair<void *, size_t>> maps; // dmabuf fd -> mapping
    bool acquired = false, started = false;
    PixelFormat fmt;
    unsigned w = 0, h = 0, stride = 0;
    int timeout_ms = 2000;
    // one-frame slot, filled by the libcamera thread
    std::mutex mu;
    std::condition_variable cv;
    std::vector<uint8_t> back, front; // Y, Cb, Cr planar 4:2:0
    bool fresh = false, gone = false;
    long dropped = 0;
    int sticky = 0;

    void onRequest(Request *r);
    void onDisconnect()
    {
        std::lock_guard<std::mutex> l(mu);
        gone = true;
        cv.notify_all();
    }
    ~LcCam()
    {
        if (cam) {
            if (started)
                cam->stop();
            cam->requestCompleted.disconnect(this);
            cam->disconnected.disconnect(this);
        }
        requests.clear();
        for (auto &m : maps)
            munmap(m.second.first, m.second.second);
        alloc.reset();
        if (cam && acquired)
            cam->release();
        cam.reset();
        if (cm)
            cm->stop();
    }
};

const uint8_t *plane_ptr(LcCam *c, const FrameBuffer::Plane &p)
{
    auto it = c->maps.find(p.fd.get());
    if (it == c->maps.end())
        return nullptr;
    return static_cast<const uint8_t *>(it->second.first) + p.offset;
}

void LcCam::onRequest(Request *r)
{
    if (r->status() == Request::RequestCancelled)
        return;
    FrameBuffer *fb = r->buffers().begin()->second;
    if (fb->metadata().status == FrameMetadata::FrameSuccess) {
        std::lock_guard<std::mutex> l(mu);
        const auto &pl = fb->planes();
        size_t ysz = (size_t)w * h, cw = (w + 1) / 2, ch = (h + 1) / 2;
        uint8_t *Y = back.data(), *U = Y + ysz, *V = U + cw * ch;
        const uint8_t *p0 = plane_ptr(this, pl[0]);
        if (p0) {
            if (fmt == formats::YUYV) {
                for (unsigned y = 0; y < h; y++)
                    for (unsigned x = 0; x < w; x++)
                        Y[(size_t)y * w + x] = p0[(size_t)y * stride + 2 * x];
                for (size_t y = 0; y < ch; y++) {
                    const uint8_t *r0 = p0 + 2 * y * stride;
                    const uint8_t *r1 = 2 * y + 1 < h ? r0 + stride : r0;
                    for (size_t x = 0; x < cw; x++) {
                        U[y * cw + x] = (uint8_t)((r0[4 * x + 1] + r1[4 * x + 1] + 1) >> 1);
                        V[y * cw + x] = (uint8_t)((r0[4 * x + 3] + r1[4 * x + 3] + 1) >> 1);
                    }
                }
            } else {
                for (unsigned y = 0; y < h; y++)
                    memcpy(Y + (size_t)y * w, p0 + (size_t)y * stride, w);
                // chroma: its own plane(s), or following Y in one buffer
                const uint8_t *c0 =
                    pl.size() > 1 ? plane_ptr(this, pl[1]) : p0 + (size_t)stride * h;
                if (fmt == formats::NV12) {
                    for (size_t y = 0; y < ch; y++)
                        for (size_t x = 0; x < cw; x++) {
                            U[y * cw + x] = c0[y * stride + 2 * x];
                            V[y * cw + x] = c0[y * stride + 2 * x + 1];
                        }
                } else { // YUV420: Cb then Cr, stride / 2
                    size_t cs = stride / 2;
                    const uint8_t *c1 = pl.size() > 2 ? plane_ptr(this, pl[2]) : c0 + cs * ch;
                    for (size_t y = 0; y < ch; y++) {
                        memcpy(U + y * cw, c0 + y * cs, cw);
                        memcpy(V + y * cw, c1 + y * cs, cw);
                    }
                }
            }
            if (fresh)
                dropped++; // the previous frame was never read: newest wins
            fresh = true;
            cv.notify_all();
        }
    }
    r->reuse(Request::ReuseBuffers);
    cam->queueRequest(r);
}

int lc_read(rw_source *src, rw_frame *out)
{
    LcCam *c = static_cast<LcCam *>(src->impl);
    if (c->sticky)
        return c->sticky;
    try {
        std::unique_lock<std::mutex> l(c->mu);
        bool ok = c->cv.wait_for(l, std::chrono::milliseconds(c->timeout_ms),
                                 [c] { return c->fresh || c->gone; });
        if (c->gone) {
            snprintf(src->err, sizeof src->err, "%s: camera disconnected", src->name);
            return c->sticky = RW_ENODEV;
        }
        if (!ok) {
            snprintf(src->err, sizeof src->err, "%s: no frame for %.1f s (camera stalled)",
                     src->name, c->timeout_ms / 1000.0);
            return c->sticky = RW_ERRNO(ETIMEDOUT);
        }
        std::swap(c->back, c->front);
        c->fresh = false;
    } catch (...) {
        snprintf(src->err, sizeof src->err, "%s: libcamera error while reading", src->name);
        return c->sticky = RW_EIO;
    }
    size_t ysz = (size_t)c->w * c->h, cw = (c->w + 1) / 2, ch = (c->h + 1) / 2;
    memset(out, 0, sizeof *out);
    out->fmt = RW_PIX_YUV420;
    out->width = (int)c->w;
    out->height = (int)c->h;
    out->full_range = 0;
    out->plane[0] = c->front.data();
    out->plane[1] = c->front.data() + ysz;
    out->plane[2] = c->front.data() + ysz + cw * ch;
    out->stride[0] = (int)c->w;
    out->stride[1] = out->stride[2] = (int)cw;
    return RW_OK;
}

void lc_close(rw_source *src)
{
    if (!src)
        return;
    try {
        delete static_cast<LcCam *>(src->impl);
    } catch (...) {
    }
    free(src);
}

const rw_source_ops lc_ops = {"libcamera", lc_read, lc_close};

int open_impl(rw_source *src, LcCam *c, const char *id, const rw_v4l2_params *p, char *err,
              size_t errlen)
{
    setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0); // its own chatter off, unless asked for
    c->cm = std::make_unique<CameraManager>();
    if (int r = c->cm->start()) {
        snprintf(err, errlen, "libcamera:%s: camera manager failed to start: %s", id, strerror(-r));
        return RW_ENODEV;
    }
    auto cams = c->cm->cameras();
    char *end;
    long idx = strtol(id, &end, 10);
    if (*id && !*end) {
        if (idx < 0 || (size_t)idx >= cams.size()) {
            if (cams.empty())
                snprintf(err, errlen,
                         "libcamera:%s: no camera found (libcamera lists none: is the camera "
                         "connected and enabled? try 'cam --list' or 'libcamera-hello "
                         "--list-cameras'; a USB camera is v4l2:/dev/videoN)",
                         id);
            else
                snprintf(err, errlen, "libcamera:%s: no camera %ld (libcamera lists %zu: 0..%zu)",
                         id, idx, cams.size(), cams.size() - 1);
            return RW_ENODEV;
        }
        c->cam = cams[(size_t)idx];
    } else {
        c->cam = c->cm->get(id);
        if (!c->cam) {
            snprintf(err, errlen, "libcamera:%s: no camera of that id (%zu listed)", id,
                     cams.size());
            return RW_ENODEV;
        }
    }
    if (c->cam->acquire()) {
        snprintf(err, errlen, "libcamera:%s: camera is in use by another program", id);
        return RW_ERRNO(EBUSY);
    }
    c->acquired = true;
    c->config = c->cam->generateConfiguration({StreamRole::VideoRecording});
    if (!c->config || c->config->empty()) {
        snprintf(err, errlen, "libcamera:%s: cannot make a video configuration", id);
        return RW_EUNSUP;
    }
    StreamConfiguration &sc = c->config->at(0);
    if (p->width > 0 && p->height > 0)
        sc.size = Size((unsigned)p->width, (unsigned)p->height);
    sc.bufferCount = (unsigned)p->buffers;
    const PixelFormat pref[] = {formats::YUV420, formats::NV12, formats::YUYV};
    bool ok = false;
    for (const PixelFormat &pf : pref) {
        sc.pixelFormat = pf;
        if (c->config->validate() != CameraConfiguration::Invalid && sc.pixelFormat == pf) {
            ok = true;
            break;
        }
    }
    if (!ok) {
        snprintf(err, errlen, "libcamera:%s: the camera offers none of YUV420, NV12, YUYV (%s)", id,
                 sc.pixelFormat.toString().c_str());
        return RW_EUNSUP;
    }
    if (sc.bufferCount < 2) {
        snprintf(err, errlen, "libcamera:%s: %u buffer(s) granted, at least 2 are needed", id,
                 sc.bufferCount);
        return RW_EUNSUP;
    }
    if (c->cam->configure(c->config.get())) {
        snprintf(err, errlen, "libcamera:%s: configure %s failed", id, sc.toString().c_str());
        return RW_EIO;
    }
    c->stream = sc.stream();
    c->fmt = sc.pixelFormat;
    c->w = sc.size.width;
    c->h = sc.size.height;
    c->stride = sc.stride ? sc.stride : (c->fmt == formats::YUYV ? 2 * c->w : c->w);
    c->alloc = std::make_unique<FrameBufferAllocator>(c->cam);
    if (c->alloc->allocate(c->stream) < 2) {
        snprintf(err, errlen, "libcamera:%s: cannot allocate capture buffers", id);
        return RW_ENOMEM;
    }
    for (const std::unique_ptr<FrameBuffer> &fb : c->alloc->buffers(c->stream)) {
        std::map<int, size_t> len;
        for (const FrameBuffer::Plane &pl : fb->planes())
            len[pl.fd.get()] = std::max(len[pl.fd.get()], (size_t)pl.offset + pl.length);
        for (auto &l : len) {
            if (c->maps.count(l.first))
                continue;
            void *m = mmap(nullptr, l.second, PROT_READ, MAP_SHARED, l.first, 0);
            if (m == MAP_FAILED) {
                snprintf(err, errlen, "libcamera:%s: cannot map a buffer: %s", id, strerror(errno));
                return RW_ERRNO(errno);
            }
            c->maps[l.first] = {m, l.second};
        }
        std::unique_ptr<Request> r = c->cam->createRequest();
        if (!r || r->addBuffer(c->stream, fb.get())) {
            snprintf(err, errlen, "libcamera:%s: cannot create a request", id);
            return RW_EIO;
        }
        c->requests.push_back(std::move(r));
    }
    size_t n = (size_t)c->w * c->h + 2 * (size_t)((c->w + 1) / 2) * ((c->h + 1) / 2);
    c->back.assign(n, 0);
    c->front.assign(n, 0);
    c->timeout_ms = p->timeout_ms;
    c->cam->requestCompleted.connect(c, &LcCam::onRequest);
    c->cam->disconnected.connect(c, &LcCam::onDisconnect);
    ControlList ctl(controls::controls);
    if (p->fps > 0) {
        int64_t us = (int64_t)(1e6 / p->fps + 0.5);
        ctl.set(controls::FrameDurationLimits, Span<const int64_t, 2>({us, us}));
    }
    if (c->cam->start(&ctl)) {
        snprintf(err, errlen, "libcamera:%s: cannot start the camera", id);
        return RW_EIO;
    }
    c->started = true;
    for (auto &r : c->requests)
        c->cam->queueRequest(r.get());
    src->width = (int)c->w;
    src->height = (int)c->h;
    src->fps = p->fps > 0 ? p->fps : 0;
    return RW_OK;
}

} // namespace

extern "C" int rw_libcamera_available(void)
{
    return 1;
}

extern "C" int rw_source_open_libcamera(rw_source **out, const char *id, const rw_v4l2_params *pp,
                                        char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out)
        return RW_EINVAL;
    *out = nullptr;
    rw_v4l2_params p;
    if (pp)
        p = *pp;
    else
        rw_v4l2_default_params(&p);
    rw_source *src = static_cast<rw_source *>(calloc(1, sizeof *src));
    if (!src)
        return RW_ENOMEM;
    src->ops = &lc_ops;
    src->frames_expected = -1;
    snprintf(src->name, sizeof src->name, "libcamera:%s", id ? id : "0");
    LcCam *c = nullptr;
    int rc;
    try {
        c = new LcCam();
        src->impl = c;
        rc = open_impl(src, c, id && *id ? id : "0", &p, err, errlen);
    } catch (const std::exception &e) {
        snprintf(err, errlen, "libcamera:%s: %s", id ? id : "0", e.what());
        rc = RW_EIO;
    } catch (...) {
        snprintf(err, errlen, "libcamera:%s: unknown libcamera error", id ? id : "0");
        rc = RW_EIO;
    }
    if (rc != RW_OK) {
        lc_close(src);
        return rc;
    }
    *out = src;
    return RW_OK;
}

extern "C" long rw_libcamera_dropped(const rw_source *src)
{
    if (!src || src->ops != &lc_ops)
        return -1;
    return static_cast<const LcCam *>(src->impl)->dropped;
}

#else /* built without libcamera */

extern "C" int rw_libcamera_available(void)
{
    return 0;
}

extern "C" int rw_source_open_libcamera(rw_source **out, const char *id, const rw_v4l2_params *p,
                                        char *err, size_t errlen)
{
    (void)p;
    if (out)
        *out = nullptr;
    if (err && errlen)
        snprintf(err, errlen,
                 "libcamera:%s: this ripwatch was built without libcamera (install libcamera-dev "
                 "and rebuild: see docs/deploy.md); a USB or HDMI capture device is "
                 "v4l2:/dev/videoN",
                 id ? id : "0");
    return RW_EUNSUP;
}

extern "C" long rw_libcamera_dropped(const rw_source *src)
{
    (void)src;
    return -1;
}

#endif
