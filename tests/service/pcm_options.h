// GenerateOptions for a live PCM stream, as the service tests build them.
#pragma once

#include "bailando/v1/dance.pb.h"

namespace bailando::service {

inline v1::GenerateOptions PcmOptions(int rate, int channels, v1::PcmEncoding encoding) {
  v1::GenerateOptions options;
  options.set_input(v1::INPUT_KIND_PCM);
  options.mutable_pcm()->set_sample_rate_hz(rate);
  options.mutable_pcm()->set_channels(channels);
  options.mutable_pcm()->set_encoding(encoding);
  return options;
}

}  // namespace bailando::service
