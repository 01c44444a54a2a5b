#pragma once
// A headless OpenGL context through EGL: no window system, an FBO is the render target.
//
// Platforms: Mesa's surfaceless platform (EGL_MESA_platform_surfaceless; llvmpipe on the CPU,
// or a Mesa GPU driver) and the EGL device platform (EGL_EXT_platform_device; GPUs, e.g. the
// NVIDIA driver). Auto picks the first EGL device that is not a software renderer (no
// EGL_MESA_device_software), else the surfaceless platform, else any device. The context is
// OpenGL 4.5 core, falling back to 3.3 core. All GL and EGL entry points go through libepoxy.
//
// Every failure throws EglError naming the EGL call that failed and its EGL error code.
#include <prenav/io/enum_names.hpp>

#include <memory>
#include <stdexcept>
#include <string>

namespace prenav::render {

enum class EglPlatform { Auto, Surfaceless, Device };
inline constexpr io::EnumName<EglPlatform> kEglPlatformNames[] = {
    {EglPlatform::Auto, "auto"},
    {EglPlatform::Surfaceless, "surfaceless"},
    {EglPlatform::Device, "device"}};

/// "auto" / "surfaceless" / "device" (the words config files use).
EglPlatform egl_platform_from_string(const std::string& word);
const char* to_string(EglPlatform platform);

class EglError : public std::runtime_error {
 public:
  /// `call` is the EGL call (with its salient argument), `egl_error` its eglGetError() code.
  EglError(const std::string& call, int egl_error, const std::string& detail = "");
  const std::string& call() const { return call_; }
  int egl_error() const { return egl_error_; }

 private:
  std::string call_;
  int egl_error_;
};

/// Name of an EGL error code ("EGL_BAD_DISPLAY"), or "unknown".
const char* egl_error_name(int code);

/// Mesa llvmpipe's raster threads for every renderer of this process: LP_NUM_THREADS, which
/// Mesa reads once, when the first EGL display is initialised. Unless the user set the
/// variable, sets it to `threads` (0: rasterise in the calling thread, no worker threads);
/// true when it did. Call before the first renderer is made; no effect on a GPU. Measured on
/// the 2-core VM: the direct search's one small tile per iteration renders in 0.6 ms in the
/// calling thread against 0.8-1.0 ms with two raster threads (their hand-off costs more than
/// they save), the Gauss-Newton search's 13-tile 320x256 atlases are faster with them.
bool set_software_raster_threads(int threads);

class EglContext {
 public:
  explicit EglContext(EglPlatform platform = EglPlatform::Auto);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Make this context current on the calling thread (no-op when it already is).
  void make_current() const;

  EglPlatform platform() const { return platform_; }  // the one actually used
  int gl_version() const { return gl_version_; }      // 45 or 33
  /// "surfaceless: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 core" and the like.
  const std::string& description() const { return description_; }

  struct Display;  // an initialised EGLDisplay, shared by the contexts on it (opaque)

 private:
  std::shared_ptr<Display> display_;
  void* context_ = nullptr;  // EGLContext
  EglPlatform platform_ = EglPlatform::Auto;
  int gl_version_ = 0;
  std::string description_;
};

}  // namespace prenav::render
