// The row-pair intensities of depth_pack_rows.comp as the depth kernels read them: a camera's
// pyramid level and bilinear samples of it. Included after the buffers it samples are declared.

// One camera's image at one pyramid level: w x h pixels from `off` in the packed buffer.
struct Level {
  uint off, w, h;
};
Level level0(DepthCamera c) { return Level(c.offset, c.width, c.height); }
Level level1(DepthCamera c) { return Level(c.offset1, max(c.width / 2u, 1u), max(c.height / 2u, 1u)); }

// Bilinear samples, clamped to the image (level-0 callers stay inside; a level-0 window that
// touches the border reaches up to 0.75 px beyond level 1's): two row-pair words, columns x0
// and x0 + 1, each with rows y0 (low half) and y0 + 1 (high half).
#define FLEXVO_BILINEAR(name, buf)                                                       \
  float name(Level l, vec2 pos) {                                                        \
    pos = clamp(pos, vec2(0.0), vec2(float(l.w - 1u), float(l.h - 1u)));                 \
    const int x0 = min(int(floor(pos.x)), max(int(l.w) - 2, 0));                         \
    const int y0 = min(int(floor(pos.y)), max(int(l.h) - 2, 0));                         \
    const float ax = pos.x - float(x0), ay = pos.y - float(y0);                          \
    const uint i = l.off + uint(y0) * l.w + uint(x0);                                    \
    const uvec2 q = uvec2(buf[i], buf[i + 1]);                                           \
    const vec2 top = vec2(q & 0xffffu) * (1.0 / 64.0);                                   \
    const vec2 bottom = vec2(q >> 16u) * (1.0 / 64.0);                                   \
    return mix(mix(top.x, top.y, ax), mix(bottom.x, bottom.y, ax), ay);                  \
  }
