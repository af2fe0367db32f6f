// The production ModelBackend: DanceModel::Load, StreamingDecoder::Create and the audio front end.
#pragma once

#include "service/model_backend.h"

namespace bailando::service {

ModelBackend FacadeBackend();

}  // namespace bailando::service
