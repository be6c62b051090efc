// The sliding-window line search of depth_search.comp, included once per window type:
// LINE_SSD_NAME, LINE_SSD_WINDOW (Window8 or Window16) and LINE_SSD_ZERO (its zero) are
// defined by the includer.
// SSD of the 2 hw + 1 (<= 15; <= 8 in a Window8) keyframe samples around pix (spaced step_i) against every
// position start + i ej, i in [0, steps), of the frame line; positions in the coordinates of
// the levels li / lj. The keyframe's samples are compared as gain * sample + bias (the pair's
// affine brightness, DepthPair); with p.zero_mean the windows' mean difference is taken out.
LineMatch LINE_SSD_NAME(int hw, Level li, Level lj, vec2 pix, vec2 step_i, vec2 start, vec2 ej,
                       int steps, float gain, float bias) {
  const int nw = 2 * hw + 1;
  const float zm = p.zero_mean != 0u ? 1.0 / float(nw) : 0.0;
  LINE_SSD_WINDOW ref = LINE_SSD_ZERO();
  for (int k = 0; k < nw; ++k) push(ref, gain * sample_key(li, pix + float(k - hw) * step_i) + bias);
  // Sliding window along the line; second best excludes the best's neighbours:
  // min over [0, best-2] (running min lagged by 2) and over [best+2, end].
  LINE_SSD_WINDOW win = LINE_SSD_ZERO();
  for (int k = 0; k < nw - 1; ++k) push(win, sample_frame(lj, start + float(k - hw) * ej));
  float best = 1e30, best_prev = 1e30, best_next = 1e30, left = 1e30, right = 1e30;
  float lag1 = 1e30, lag2 = 1e30, running = 1e30;  // SSD at i-1, i-2; min over [0, i-3]
  int ib = -1, running_i = -1, left_i = -1, right_i = -1;
  for (int i = 0; i < steps; ++i) {
    push(win, sample_frame(lj, start + float(i + hw) * ej));
    const float e = window_ssd(win, ref, float(16 - nw), zm);
    if (lag2 < running) {  // now min over [0, i-2]
      running = lag2;
      running_i = i - 2;
    }
    if (i == ib + 1) best_next = e;
    if (e < best) {
      best = e;
      ib = i;
      best_prev = lag1;
      left = running;
      left_i = running_i;
      right = 1e30;
      right_i = -1;
      best_next = 1e30;
    } else if (i >= ib + 2 && e < right) {
      right = e;
      right_i = i;
    }
    lag2 = lag1;
    lag1 = e;
  }
  return LineMatch(best, best_prev, best_next, min(left, right), ib, left <= right ? left_i : right_i);
}
