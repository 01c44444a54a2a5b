#include <prenav/io/config.hpp>
#include <prenav/io/data_paths.hpp>
#include <prenav/render/batch_renderer.hpp>

#include <epoxy/gl.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace prenav::render {

namespace fs = std::filesystem;

RendererConfig RendererConfig::from_config(const io::ConfigNode& node) {
  RendererConfig c;
  c.camera = CameraIntrinsics::from_config(node.child("camera"));
  c.downscale = node.get_int_or("downscale", c.downscale);
  if (c.downscale < 1) node.fail("downscale", "must be >= 1");
  c.platform = node.get_enum_or("platform", kEglPlatformNames, c.platform);
  c.near_m = node.get_positive_or("near_m", c.near_m);
  c.far_m = node.get_positive_or("far_m", c.far_m);
  if (c.far_m <= c.near_m) node.fail("far_m", "must be > near_m");
  c.shader_dir = node.get_string_or("shader_dir", "");
  c.max_tiles = node.get_int_or("max_tiles", c.max_tiles);
  c.cull_back_faces = node.get_bool_or("cull_back_faces", c.cull_back_faces);
  c.tiles_per_draw = node.get_int_or("tiles_per_draw", c.tiles_per_draw);
  if (c.tiles_per_draw < 0) node.fail("tiles_per_draw", "must be >= 0 (0: one draw)");
  if (c.max_tiles < 1 || c.max_tiles > kMaxTiles) {
    node.fail("max_tiles", fmt::format("must be 1..{} (poses per render: the renderer's uniform "
                                       "block), got {}",
                                       kMaxTiles, c.max_tiles));
  }
  if (c.downscale > std::min(c.camera.width, c.camera.height)) {
    node.fail("downscale", fmt::format("must be at most the camera's {}x{} px (a tile of at least "
                                       "1 px), got {}",
                                       c.camera.width, c.camera.height, c.downscale));
  }
  const CameraIntrinsics tile = c.tile_camera();
  const long long atlas_px = static_cast<long long>(c.max_tiles) * tile.width * tile.height;
  if (atlas_px > kMaxAtlasPixels) {
    node.fail("max_tiles",
              fmt::format("{} tiles of {}x{} px make an atlas of {} px, more than the renderer's "
                          "{} (its largest texture); fewer tiles, a larger downscale or a smaller "
                          "camera",
                          c.max_tiles, tile.width, tile.height, atlas_px, kMaxAtlasPixels));
  }
  c.grazing_darkening = node.get_in_range_or("grazing_darkening", 0.0, 1.0, c.grazing_darkening);
  node.finish();
  return c;
}

std::vector<std::string> shader_search_paths(const std::string& explicit_dir) {
  return io::shader_dirs(explicit_dir);
}

cv::Mat Atlas::tile(int k) const {
  if (k < 0 || k >= tile_count_) {
    throw std::out_of_range(fmt::format("tile {} of an atlas of {}", k, tile_count_));
  }
  return image_.rowRange(k * tile_height_, (k + 1) * tile_height_);
}

cv::Mat Atlas::surface(int k) const {
  if (surface_.empty()) throw std::logic_error("the renderer has no geometry outputs");
  if (k < 0 || k >= tile_count_) {
    throw std::out_of_range(fmt::format("tile {} of an atlas of {}", k, tile_count_));
  }
  return surface_.rowRange(k * tile_height_, (k + 1) * tile_height_);
}

cv::Mat Atlas::groups(int k) const {
  if (groups_.empty()) throw std::logic_error("the renderer has no geometry outputs");
  if (k < 0 || k >= tile_count_) {
    throw std::out_of_range(fmt::format("tile {} of an atlas of {}", k, tile_count_));
  }
  return groups_.rowRange(k * tile_height_, (k + 1) * tile_height_);
}

namespace {

constexpr const char* kShaderFiles[] = {"ir.vert", "ir.geom", "ir.frag"};

std::string find_shader_dir(const std::string& explicit_dir) {
  const auto paths = shader_search_paths(explicit_dir);
  for (const std::string& p : paths) {
    bool all = true;
    for (const char* f : kShaderFiles) all = all && fs::exists(fs::path(p) / f);
    if (all) return p;
  }
  std::string tried;
  for (const auto& p : paths) tried += "\n  " + p;
  throw std::runtime_error("render shaders (ir.vert, ir.geom, ir.frag) not found; tried:" + tried +
                           "\n(set PRENAV_SHADER_DIR or the renderer's shader_dir)");
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read shader " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

GLuint compile(GLenum stage, const std::string& header, const fs::path& path) {
  const std::string body = read_text(path);
  const std::string source = header + "#line 1\n" + body;
  GLuint shader = glCreateShader(stage);
  const char* src = source.c_str();
  glShaderSource(shader, 1, &src, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint len = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<std::size_t>(std::max(len, 1)), '\0');
    glGetShaderInfoLog(shader, len, nullptr, log.data());
    glDeleteShader(shader);
    throw std::runtime_error(fmt::format("shader {} does not compile:\n{}", path.string(), log));
  }
  return shader;
}

void check_gl(const char* what) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    throw std::runtime_error(fmt::format("OpenGL error 0x{:04X} in {}", e, what));
}

struct Vertex {
  float position[3];
  float normal[3];
  float temperature;
  float group;
};

std::vector<Vertex> vertices_of(const Mesh& mesh) {
  std::vector<Vertex> vertices(mesh.positions_L.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      vertices[i].position[k] = mesh.positions_L[i][k];
      vertices[i].normal[k] = mesh.normals_L[i][k];
    }
    vertices[i].temperature = mesh.temperature[i];
    vertices[i].group = mesh.group.empty() ? 0.0f : static_cast<float>(mesh.group[i]);
  }
  return vertices;
}

}  // namespace

namespace {
Eigen::Vector3f wing_span_L_m_of(const Mesh& mesh) { return wing_span_L_m(mesh); }
}  // namespace

struct BatchRenderer::Impl {
  RendererConfig config;
  CameraIntrinsics tile_camera;
  EglContext context;
  Eigen::Vector3f rotation_pivot_L_m;
  Eigen::Vector3f wing_span_L_m;
  int max_tiles = 0;
  int w = 0, h = 0;
  bool reversed_z = false;
  bool texture_views = false;
  bool sub_image = false;
  bool persistent = false;
  GLuint program = 0, vao = 0, vbo = 0, ibo = 0, ubo = 0, pbo = 0;
  GLuint color = 0, depth = 0;
  GLuint surface = 0, groups = 0;  // geometry_outputs: lead-frame surface point, group emission
  GLsizei index_count = 0;
  std::size_t vertex_count = 0;
  std::size_t color_bytes = 0, surface_bytes = 0, groups_bytes = 0;  // per tile
  GLint first_tile_location = -1;
  void* mapped = nullptr;
  std::vector<unsigned char> owned;  // the atlas when the PBO cannot stay mapped
  std::vector<float> pose_data;
  struct Target {
    GLuint fbo = 0, color_view = 0, depth_view = 0, surface_view = 0, groups_view = 0;
  };
  std::map<int, Target> targets;  // by tile count (texture views) or one at max_tiles
  Atlas atlas;

  Impl(const RendererConfig& c, const Mesh& mesh)
      : config(c),
        tile_camera(c.tile_camera()),
        context(c.platform),
        rotation_pivot_L_m(mesh.rotation_pivot_L_m),
        wing_span_L_m(wing_span_L_m_of(mesh)) {
    setup(mesh);
  }

  ~Impl() {
    try {
      context.make_current();
    } catch (...) {
      return;  // the context dies with EglContext anyway
    }
    for (auto& [n, t] : targets) {
      glDeleteFramebuffers(1, &t.fbo);
      if (t.color_view != color) glDeleteTextures(1, &t.color_view);
      if (t.depth_view != depth) glDeleteTextures(1, &t.depth_view);
      if (t.surface_view != surface) glDeleteTextures(1, &t.surface_view);
      if (t.groups_view != groups) glDeleteTextures(1, &t.groups_view);
    }
    if (mapped != nullptr) {
      glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo);
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    }
    const GLuint buffers[] = {vbo, ibo, ubo, pbo};
    glDeleteBuffers(4, buffers);
    const GLuint textures[] = {color, depth, surface, groups};
    glDeleteTextures(4, textures);
    glDeleteVertexArrays(1, &vao);
    glDeleteProgram(program);
  }

  void setup(const Mesh& mesh) {
    if (config.near_m <= 0.0 || config.far_m <= config.near_m) {
      throw std::invalid_argument("renderer needs 0 < near_m < far_m");
    }
    if (mesh.positions_L.empty() || mesh.indices.empty() ||
        mesh.normals_L.size() != mesh.positions_L.size() ||
        mesh.temperature.size() != mesh.positions_L.size()) {
      throw std::invalid_argument("renderer mesh is empty or its attribute arrays differ in size");
    }
    w = tile_camera.width;
    h = tile_camera.height;
    const int gl = context.gl_version();
    reversed_z = gl >= 45 || epoxy_has_gl_extension("GL_ARB_clip_control");
    texture_views = gl >= 43 || (epoxy_has_gl_extension("GL_ARB_texture_view") &&
                                 epoxy_has_gl_extension("GL_ARB_texture_storage"));
    sub_image = gl >= 45 || epoxy_has_gl_extension("GL_ARB_get_texture_sub_image");
    persistent = gl >= 44 || epoxy_has_gl_extension("GL_ARB_buffer_storage");
    const bool vs_layer = !config.force_geometry_shader &&
                          epoxy_has_gl_extension("GL_ARB_shader_viewport_layer_array");

    GLint max_layers = 0, max_block = 0, max_size = 0;
    glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
    glGetIntegerv(GL_MAX_UNIFORM_BLOCK_SIZE, &max_block);
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    const int gl_tiles = std::min<int>(max_layers, max_block / 64);
    if (config.max_tiles < 1 || config.max_tiles > gl_tiles) {
      throw std::invalid_argument(fmt::format("renderer max_tiles {} outside 1..{} ({})",
                                              config.max_tiles, gl_tiles, context.description()));
    }
    if (w > max_size || h > max_size) {
      throw std::invalid_argument(
          fmt::format("tile {}x{} exceeds GL_MAX_TEXTURE_SIZE {}", w, h, max_size));
    }
    max_tiles = config.max_tiles;

    // ---- program
    const fs::path dir = find_shader_dir(config.shader_dir);
    std::string header = "#version 330 core\n";
    if (vs_layer) header += "#extension GL_ARB_shader_viewport_layer_array : require\n";
    header += fmt::format("#define PRENAV_MAX_TILES {}\n", max_tiles);
    if (vs_layer) header += "#define PRENAV_VS_LAYER 1\n";
    if (config.geometry_outputs) header += "#define PRENAV_GEOMETRY_OUTPUTS 1\n";
    std::vector<GLuint> shaders{compile(GL_VERTEX_SHADER, header, dir / "ir.vert")};
    if (!vs_layer) shaders.push_back(compile(GL_GEOMETRY_SHADER, header, dir / "ir.geom"));
    shaders.push_back(compile(GL_FRAGMENT_SHADER, header, dir / "ir.frag"));
    program = glCreateProgram();
    for (GLuint s : shaders) glAttachShader(program, s);
    glLinkProgram(program);
    for (GLuint s : shaders) glDeleteShader(s);
    GLint ok = GL_FALSE;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (ok != GL_TRUE) {
      GLint len = 0;
      glGetProgramiv(program, GL_INFO_LOG_LENGTH, &len);
      std::string log(static_cast<std::size_t>(std::max(len, 1)), '\0');
      glGetProgramInfoLog(program, len, nullptr, log.data());
      throw std::runtime_error("render shaders do not link:\n" + log);
    }
    glUseProgram(program);
    glUniformBlockBinding(program, glGetUniformBlockIndex(program, "Poses"), 0);

    // Clip space of the OpenCV pinhole: window x = u + 0.5 and window y = v + 0.5 (GL pixel
    // centres at half-integers; window row 0 is the first row read back, so v = 0 is the top
    // row of the tile in memory): x_ndc = (2 fx x/z + 2 cx + 1)/W - 1, likewise y.
    const CameraIntrinsics& cam = tile_camera;
    const double n = config.near_m, f = config.far_m;
    double az = 0, bz = 0;
    if (reversed_z) {  // z_ndc = n (f - z) / (z (f - n)): 1 at near, 0 at far
      az = -n / (f - n);
      bz = n * f / (f - n);
    } else {  // standard: -1 at near, +1 at far
      az = (f + n) / (f - n);
      bz = -2.0 * n * f / (f - n);
    }
    glUniform4f(glGetUniformLocation(program, "u_proj_xy"), static_cast<float>(2.0 * cam.fx / w),
                static_cast<float>((2.0 * cam.cx + 1.0) / w - 1.0),
                static_cast<float>(2.0 * cam.fy / h),
                static_cast<float>((2.0 * cam.cy + 1.0) / h - 1.0));
    glUniform2f(glGetUniformLocation(program, "u_proj_z"), static_cast<float>(az),
                static_cast<float>(bz));
    first_tile_location = glGetUniformLocation(program, "u_first_tile");
    glUniform1f(glGetUniformLocation(program, "u_grazing"),
                static_cast<float>(config.grazing_darkening));

    // ---- geometry
    const std::vector<Vertex> vertices = vertices_of(mesh);
    vertex_count = vertices.size();
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(1, &vbo);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)),
                 vertices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
                 mesh.indices.data(), GL_STATIC_DRAW);
    index_count = static_cast<GLsizei>(mesh.indices.size());
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                          reinterpret_cast<void*>(offsetof(Vertex, position)));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                          reinterpret_cast<void*>(offsetof(Vertex, normal)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                          reinterpret_cast<void*>(offsetof(Vertex, temperature)));
    glEnableVertexAttribArray(3);
    glVertexAttribPointer(3, 1, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                          reinterpret_cast<void*>(offsetof(Vertex, group)));

    glGenBuffers(1, &ubo);
    glBindBuffer(GL_UNIFORM_BUFFER, ubo);
    glBufferData(GL_UNIFORM_BUFFER, static_cast<GLsizeiptr>(max_tiles) * 64, nullptr,
                 GL_DYNAMIC_DRAW);
    glBindBufferBase(GL_UNIFORM_BUFFER, 0, ubo);
    pose_data.assign(static_cast<std::size_t>(max_tiles) * 16, 0.0f);

    // ---- render targets: one layer per tile
    color = make_array(GL_R8, GL_RED, GL_UNSIGNED_BYTE);
    depth = make_array(GL_DEPTH_COMPONENT32F, GL_DEPTH_COMPONENT, GL_FLOAT);
    const auto px = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    color_bytes = px;
    if (config.geometry_outputs) {
      surface = make_array(GL_RGBA32F, GL_RGBA, GL_FLOAT);
      groups = make_array(GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE);
      surface_bytes = 16 * px;
      groups_bytes = 4 * px;
    }

    // ---- readback buffer: the intensity of every tile, then (geometry outputs) the surface
    // points, then the group emissions
    const auto bytes = static_cast<GLsizeiptr>(max_tiles) *
                       static_cast<GLsizeiptr>(color_bytes + surface_bytes + groups_bytes);
    glGenBuffers(1, &pbo);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo);
    if (persistent) {
      const GLbitfield flags = GL_MAP_READ_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
      glBufferStorage(GL_PIXEL_PACK_BUFFER, bytes, nullptr, flags);
      mapped = glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, bytes, flags);
      if (mapped == nullptr) throw std::runtime_error("cannot map the readback buffer");
    } else {
      glBufferData(GL_PIXEL_PACK_BUFFER, bytes, nullptr, GL_STREAM_READ);
      owned.resize(static_cast<std::size_t>(bytes));
    }
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);

    // ---- fixed state
    glEnable(GL_DEPTH_TEST);
    // Third-party meshes are not reliably wound: cull only what the sidecar says is closed.
    // Counter-clockwise seen from outside in the camera frame (x right, y down) comes out
    // clockwise in window coordinates, whose y runs with the image row v.
    if (mesh.closed_outward && config.cull_back_faces) {
      glEnable(GL_CULL_FACE);
      glCullFace(GL_BACK);
      glFrontFace(GL_CW);
    } else {
      glDisable(GL_CULL_FACE);
    }
    glDisable(GL_BLEND);
    glDisable(GL_DITHER);
    if (reversed_z) {
      glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
      glDepthFunc(GL_GREATER);
      glClearDepth(0.0);
    } else {
      glDepthFunc(GL_LESS);
      glClearDepth(1.0);
    }
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    check_gl("renderer setup");
  }

  void update_mesh(const Mesh& mesh) {
    if (mesh.positions_L.size() != vertex_count || mesh.normals_L.size() != vertex_count ||
        mesh.temperature.size() != vertex_count) {
      throw std::invalid_argument("update_mesh: another vertex count than the renderer's mesh");
    }
    context.make_current();
    const std::vector<Vertex> vertices = vertices_of(mesh);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)),
                    vertices.data());
    check_gl("update_mesh");
  }

  GLuint make_array(GLenum internal, GLenum format, GLenum type) const {
    GLuint tex = 0;
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex);
    if (texture_views) {
      glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, internal, w, h, max_tiles);
    } else {
      glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, static_cast<GLint>(internal), w, h, max_tiles, 0, format,
                   type, nullptr);
    }
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAX_LEVEL, 0);
    return tex;
  }

  // A layered framebuffer of exactly n layers (texture views of the first n), so clearing and
  // binning touch only the tiles drawn; without views, one framebuffer of all layers.
  const Target& target(int n) {
    const int key = texture_views ? n : max_tiles;
    auto it = targets.find(key);
    if (it != targets.end()) return it->second;
    Target t;
    const auto view = [&](GLuint tex, GLenum format) {
      if (!texture_views) return tex;
      GLuint v = 0;
      glGenTextures(1, &v);
      glTextureView(v, GL_TEXTURE_2D_ARRAY, tex, format, 0, 1, 0, static_cast<GLuint>(n));
      return v;
    };
    t.color_view = view(color, GL_R8);
    t.depth_view = view(depth, GL_DEPTH_COMPONENT32F);
    glGenFramebuffers(1, &t.fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
    glFramebufferTexture(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, t.color_view, 0);
    glFramebufferTexture(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, t.depth_view, 0);
    if (config.geometry_outputs) {
      t.surface_view = view(surface, GL_RGBA32F);
      t.groups_view = view(groups, GL_RGBA8);
      glFramebufferTexture(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, t.surface_view, 0);
      glFramebufferTexture(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2, t.groups_view, 0);
      const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
      glDrawBuffers(3, buffers);
    }
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error(fmt::format("render framebuffer incomplete: 0x{:04X}", status));
    }
    check_gl("render target");
    return targets.emplace(key, t).first->second;
  }

  // Waits for a fence and deletes it.
  static void wait_for(GLsync fence) {
    GLenum wait = GL_TIMEOUT_EXPIRED;
    while (wait == GL_TIMEOUT_EXPIRED) {
      wait = glClientWaitSync(fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1'000'000'000);
    }
    glDeleteSync(fence);
    if (wait == GL_WAIT_FAILED) throw std::runtime_error("render: glClientWaitSync failed");
  }

  const Atlas& render(const std::vector<geo::RelativePose>& poses) {
    const int n = static_cast<int>(poses.size());
    if (n < 1 || n > max_tiles) {
      throw std::invalid_argument(fmt::format("render: {} poses, need 1..{}", n, max_tiles));
    }
    context.make_current();
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < n; ++k) {  // column-major [C s; 0 1]
      float* m = pose_data.data() + 16 * k;
      const geo::Mat3& C = poses[static_cast<std::size_t>(k)].C_L_c;
      const geo::Vec3& s = poses[static_cast<std::size_t>(k)].s_c;
      for (int col = 0; col < 3; ++col) {
        for (int row = 0; row < 3; ++row) m[4 * col + row] = static_cast<float>(C(row, col));
        m[4 * col + 3] = 0.0f;
        m[12 + col] = static_cast<float>(s(col));
      }
      m[15] = 1.0f;
    }
    glBindBuffer(GL_UNIFORM_BUFFER, ubo);
    glBufferSubData(GL_UNIFORM_BUFFER, 0, static_cast<GLsizeiptr>(n) * 64, pose_data.data());

    const Target& t = target(n);
    glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
    glViewport(0, 0, w, h);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glUseProgram(program);
    glBindVertexArray(vao);
    const int chunk = config.tiles_per_draw > 0 ? config.tiles_per_draw : n;
    for (int first = 0; first < n; first += chunk) {
      glUniform1i(first_tile_location, first);
      glDrawElementsInstanced(GL_TRIANGLES, index_count, GL_UNSIGNED_INT, nullptr,
                              std::min(chunk, n - first));
    }

    // The draw's end (a fence: timing only; the transfers below would wait for it anyway).
    wait_for(glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0));
    const auto drawn = std::chrono::steady_clock::now();

    // One transfer per output of the n layers into the pixel buffer, then wait for them.
    const auto un = static_cast<std::size_t>(n);
    const std::size_t off_surface = un * color_bytes;
    const std::size_t off_groups = off_surface + un * surface_bytes;
    const std::size_t bytes = off_groups + un * groups_bytes;
    glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const auto read = [&](GLuint tex, GLenum format, GLenum type, std::size_t offset,
                          std::size_t size) {
      void* at = reinterpret_cast<void*>(offset);  // NOLINT: an offset into the bound PBO
      if (sub_image) {
        glGetTextureSubImage(tex, 0, 0, 0, 0, w, h, n, format, type, static_cast<GLsizei>(size),
                             at);
      } else {
        glBindTexture(GL_TEXTURE_2D_ARRAY, tex);
        glGetTexImage(GL_TEXTURE_2D_ARRAY, 0, format, type, at);
      }
    };
    read(color, GL_RED, GL_UNSIGNED_BYTE, 0, un * color_bytes);
    if (config.geometry_outputs) {
      read(surface, GL_RGBA, GL_FLOAT, off_surface, un * surface_bytes);
      read(groups, GL_RGBA, GL_UNSIGNED_BYTE, off_groups, un * groups_bytes);
    }
    wait_for(glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0));
    unsigned char* pixels = static_cast<unsigned char*>(mapped);
    if (mapped == nullptr) {
      const void* src = glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, static_cast<GLsizeiptr>(bytes),
                                         GL_MAP_READ_BIT);
      if (src == nullptr) throw std::runtime_error("render: cannot map the readback buffer");
      std::memcpy(owned.data(), src, bytes);
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
      pixels = owned.data();
    }
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    check_gl("render");
    atlas.image_ = cv::Mat(n * h, w, CV_8UC1, pixels);
    if (config.geometry_outputs) {
      atlas.surface_ = cv::Mat(n * h, w, CV_32FC4, pixels + off_surface);
      atlas.groups_ = cv::Mat(n * h, w, CV_8UC4, pixels + off_groups);
    }
    atlas.tile_count_ = n;
    atlas.tile_width_ = w;
    atlas.tile_height_ = h;
    const auto done = std::chrono::steady_clock::now();
    atlas.draw_s_ = std::chrono::duration<double>(drawn - start).count();
    atlas.readback_s_ = std::chrono::duration<double>(done - drawn).count();
    return atlas;
  }
};

BatchRenderer::BatchRenderer(const RendererConfig& config, const Mesh& mesh)
    : impl_(std::make_unique<Impl>(config, mesh)) {}
BatchRenderer::~BatchRenderer() = default;
const Atlas& BatchRenderer::render(const std::vector<geo::RelativePose>& poses) {
  return impl_->render(poses);
}
int BatchRenderer::max_tiles() const { return impl_->max_tiles; }
const RendererConfig& BatchRenderer::config() const { return impl_->config; }
void BatchRenderer::update_mesh(const Mesh& mesh) { impl_->update_mesh(mesh); }
const EglContext& BatchRenderer::context() const { return impl_->context; }
const Eigen::Vector3f& BatchRenderer::model_rotation_pivot_L_m() const {
  return impl_->rotation_pivot_L_m;
}
const Eigen::Vector3f& BatchRenderer::model_wing_span_L_m() const { return impl_->wing_span_L_m; }

}  // namespace prenav::render
