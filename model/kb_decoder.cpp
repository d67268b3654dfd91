#include "model/kb_decoder.h"

#include <stdexcept>

#include "engine/ops.h"

namespace mondi::model {

KBDecoder::KBDecoder(ParamBuilder& b, const DepthNetConfig& cfg, const std::string& prefix, int latent_channels,
                     const std::vector<int>& skip_channels)
    : act_(cfg.activation), slope_(cfg.leaky_slope) {
  if (skip_channels.size() != 4) throw std::invalid_argument("KBDecoder: needs 4 skip connections");
  int cin = latent_channels;
  for (int j = 4; j >= 0; --j) {
    const int cout = cfg.decoder_filters[4 - j], cskip = j > 0 ? skip_channels[j - 1] : 0;
    const std::string p = prefix + ".deconv" + std::to_string(j);
    Block blk;
    b.block(p + ".deconv");
    blk.up = make_conv(b, p + ".deconv.conv", 3, cin, cout, 1);
    b.block(p + ".conv");
    blk.fuse = make_conv(b, p + ".conv", 3, cout + cskip, cout, 1);
    blocks_.push_back(blk);
    cin = cout;
  }
  b.block(prefix + ".output0");
  output_ = make_conv(b, prefix + ".output0", 3, cin, 1, 1);
}

Var KBDecoder::forward(const Var& latent, const std::vector<Var>& skips, int64_t H, int64_t W) const {
  if (skips.size() != 4) throw std::invalid_argument("KBDecoder: needs 4 skip connections");
  Var x = latent;
  for (int j = 4; j >= 0; --j) {
    const Block& blk = blocks_[4 - j];
    const int64_t h = j > 0 ? skips[j - 1].dim(1) : H, w = j > 0 ? skips[j - 1].dim(2) : W;
    Var u = blk.up.upsampled(x, h, w, act_, slope_);
    x = blk.fuse(j > 0 ? concat({u, skips[j - 1]}, -1) : u, act_, slope_);
  }
  return output_(x);
}

}  // namespace mondi::model
