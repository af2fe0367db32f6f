// DanceModel / GenerationSession on top of the LibTorch model core: window planning as the
// reference sampler does it, greedy code selection, VQ-VAE decode to world joints.
#include "core/generation/dance_model.h"

#include <omp.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <future>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/generation/pose_decoder.h"
#include "core/generation/window_plan.h"
#include "core/model/gpt_step_engine.h"
#include "core/model/model_io.h"
#include "core/model/pose.h"
#include "core/model/vqvae.h"

namespace bailando {
namespace {

using model::GptStepInput;

// The calling thread's OpenMP thread count (what ATen and OpenBLAS use for work this thread
// starts), after ATen's one-time per-thread initialisation, which would otherwise override it
// on the thread's first ATen call. Returns the count before.
int SetCallingThreadOmpThreads(int threads) {
  at::get_num_threads();
  const int previous = omp_get_max_threads();
  if (previous != threads) omp_set_num_threads(threads);
  return previous;
}

// Sets the calling thread's OpenMP thread count for the scope. at::set_num_threads() is not used:
// it also rebuilds a process-wide pthreadpool on every call and sets the default for threads that
// start later.
class ScopedIntraOpThreads {
 public:
  explicit ScopedIntraOpThreads(int threads) {
    if (threads <= 0) return;
    previous_ = SetCallingThreadOmpThreads(threads);
    changed_ = previous_ != threads;
  }
  ~ScopedIntraOpThreads() {
    if (changed_) omp_set_num_threads(previous_);
  }
  ScopedIntraOpThreads(const ScopedIntraOpThreads&) = delete;
  ScopedIntraOpThreads& operator=(const ScopedIntraOpThreads&) = delete;

 private:
  int previous_ = 0;
  bool changed_ = false;
};

absl::Status CheckCodes(absl::Span<const int64_t> codes, int64_t vocab, const char* half) {
  for (size_t i = 0; i < codes.size(); ++i) {
    if (codes[i] < 0 || codes[i] >= vocab) {
      return absl::InvalidArgumentError(absl::StrCat(half, " code ", codes[i], " at index ", i,
                                                     " is outside the codebook [0, ", vocab, ")"));
    }
  }
  return absl::OkStatus();
}

class DanceModelImpl;

class GenerationSessionImpl final : public GenerationSession {
 public:
  GenerationSessionImpl(const DanceModelImpl* owner, int64_t start_up, int64_t start_down,
                        int shift, const SamplingOptions& sampling)
      : owner_(owner), shift_(shift), sampling_(sampling) {
    codes_.up.push_back(start_up);
    codes_.down.push_back(start_down);
  }

  absl::Status AppendMusic(absl::Span<const float> frames) override {
    if (end_of_music_) return absl::FailedPreconditionError("AppendMusic after EndOfMusic");
    if (frames.size() % kMusicFeatureDim != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("music: ", frames.size(), " floats is not a multiple of ", kMusicFeatureDim,
                       " (one frame = ", kMusicFeatureDim, " features)"));
    }
    for (size_t i = 0; i < frames.size(); ++i) {
      if (!std::isfinite(frames[i])) {
        return absl::InvalidArgumentError(
            absl::StrCat("music frame ", music_frames() + i / kMusicFeatureDim, ", feature ",
                         i % kMusicFeatureDim, " is not finite (", frames[i], ")"));
      }
    }
    music_.insert(music_.end(), frames.begin(), frames.end());
    return absl::OkStatus();
  }
  void EndOfMusic() override { end_of_music_ = true; }
  bool StepReady() const override { return music_frames() >= steps_done_ + 2; }
  bool Finished() const override { return end_of_music_ && !StepReady(); }
  int64_t music_frames() const override {
    return music_dropped_ + static_cast<int64_t>(music_.size()) / kMusicFeatureDim;
  }
  int64_t steps_done() const override { return steps_done_; }
  const DanceCodes& codes() const override { return codes_; }

  const DanceModelImpl* owner() const { return owner_; }
  const SamplingOptions& sampling() const { return sampling_; }

  // The engine input of the next step: music m[w + 1 .. w + t] and codes [w, w + t).
  GptStepInput NextInput(int64_t block_size) const {
    const Window window = PlanWindow(steps_done_, block_size, shift_);
    GptStepInput in;
    in.cache = &cache_;
    in.window_start = window.start;
    in.context = window.context;
    in.music = music_.data() + (window.start + 1 - music_dropped_) * kMusicFeatureDim;
    in.codes_up = codes_.up.data() + window.start;
    in.codes_down = codes_.down.data() + window.start;
    return in;
  }

  void Append(int64_t up, int64_t down, int64_t block_size) {
    codes_.up.push_back(up);
    codes_.down.push_back(down);
    ++steps_done_;
    // Music before the next window's start is never read again.
    const int64_t keep_from = PlanWindow(steps_done_, block_size, shift_).start + 1;
    if (keep_from - music_dropped_ > 256) {
      const int64_t drop = keep_from - music_dropped_;
      music_.erase(music_.begin(), music_.begin() + drop * kMusicFeatureDim);
      music_dropped_ += drop;
    }
  }

 private:
  const DanceModelImpl* owner_;
  int shift_;
  SamplingOptions sampling_;
  std::vector<float> music_;  // (frames kept, 438); frame i here is stream frame music_dropped_ + i
  int64_t music_dropped_ = 0;
  bool end_of_music_ = false;
  DanceCodes codes_;
  int64_t steps_done_ = 0;
  // The step engine updates the cache; it is state of the stream, not of its observable value.
  mutable model::GptStreamCache cache_;
};

class DanceModelImpl final : public DanceModel, public PoseDecoder {
 public:
  static absl::StatusOr<std::shared_ptr<DanceModelImpl>> Create(const std::string& dir,
                                                                const LoadOptions& options) {
    if (options.intra_op_threads < 0 || options.intra_op_threads > 1024) {
      return absl::InvalidArgumentError(
          absl::StrCat("LoadOptions.intra_op_threads = ", options.intra_op_threads,
                       " (0 = LibTorch's setting, or 1..1024)"));
    }
    std::shared_ptr<DanceModelImpl> impl(new DanceModelImpl());
    impl->options_ = options;
    ASSIGN_OR_RETURN(impl->model_, model::LoadModel(dir));
    const model::ModelConfig& config = impl->model_.config;
    const model::PrecisionChoice precision = model::ResolvePrecision(
        options.precision.value_or(config.precision.value_or(model::Precision::kFp32)));
    if (config.gpt.n_music != kMusicFeatureDim) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir, ": the model expects ", config.gpt.n_music,
                       " music features per frame; this front end makes ", kMusicFeatureDim));
    }
    ModelInfo& info = impl->info_;
    info.name = config.name;
    info.config_json = impl->model_.config_json;
    info.codebook_size_up = config.up_half.l_bins;
    info.codebook_size_down = config.down_half.l_bins;
    info.block_size = config.gpt.block_size;
    info.frames_per_code = config.up_half.frames_per_code();
    info.default_start_up = config.default_start_up;
    info.default_start_down = config.default_start_down;
    info.num_parameters = impl->model_.num_parameters();
    info.has_critic = impl->model_.gpt->has_critic();
    info.precision = precision.effective;
    info.precision_fallback_reason = precision.fallback_reason;
    impl->decode_context_ = std::max(model::DecoderContextCodes(config.up_half),
                                     model::DecoderContextCodes(config.down_half));
    // The rest skeleton needs only the VQ-VAE: estimated (0.1 s at full size) while the GPT's
    // layers pack. The future's destructor waits for it on every return path.
    std::future<motion::RestSkeleton> skeleton =
        std::async(std::launch::async, [raw = impl.get()] { return raw->MedianSkeleton(); });
    // Serving reads only the packed copies of bf16 / int8 layers: their float32 pages (340 MB at
    // full size) are dropped as each layer is packed. No-op outside the file mapping.
    model::GptStepEngine::WeightPackedCallback release;
    if (const auto& file = impl->model_.weights_file) {
      release = [file](const torch::Tensor& weight) {
        file->Release(weight.data_ptr(), weight.nbytes());
      };
    }
    ASSIGN_OR_RETURN(impl->engine_,
                     model::GptStepEngine::Create(impl->model_.gpt, precision.effective, release));
    info.rest_skeleton = skeleton.get();
    return impl;
  }

  const ModelInfo& info() const override { return info_; }

  absl::StatusOr<std::unique_ptr<GenerationSession>> NewSession(
      const SessionOptions& options) const override {
    const int64_t up = options.start_up.value_or(info_.default_start_up);
    const int64_t down = options.start_down.value_or(info_.default_start_down);
    if (up < 0 || up >= info_.codebook_size_up) {
      return absl::InvalidArgumentError(
          absl::StrCat("start code up = ", up, " is outside [0, ", info_.codebook_size_up, ")"));
    }
    if (down < 0 || down >= info_.codebook_size_down) {
      return absl::InvalidArgumentError(absl::StrCat("start code down = ", down, " is outside [0, ",
                                                     info_.codebook_size_down, ")"));
    }
    if (options.shift < 0 || options.shift > info_.block_size - 1) {
      return absl::InvalidArgumentError(absl::StrCat("shift = ", options.shift, " is outside [0, ",
                                                     info_.block_size - 1,
                                                     "] (0 = the default sliding window)"));
    }
    RETURN_IF_ERROR(ValidateSampling(options.sampling,
                                     std::min(info_.codebook_size_up, info_.codebook_size_down)));
    return std::unique_ptr<GenerationSession>(
        new GenerationSessionImpl(this, up, down, options.shift, options.sampling));
  }

  absl::Status Step(absl::Span<GenerationSession* const> sessions) const override {
    std::vector<GenerationSessionImpl*> impls;
    std::set<GenerationSession*> seen;
    for (size_t i = 0; i < sessions.size(); ++i) {
      auto* impl = dynamic_cast<GenerationSessionImpl*>(sessions[i]);
      if (impl == nullptr || impl->owner() != this) {
        return absl::InvalidArgumentError(
            absl::StrCat("session ", i, " is null or was not created by this model"));
      }
      if (!seen.insert(sessions[i]).second) {
        return absl::InvalidArgumentError(
            absl::StrCat("session ", i, " appears twice in one Step"));
      }
      if (!impl->StepReady()) {
        return absl::FailedPreconditionError(absl::StrCat(
            "session ", i, " is not ready: step ", impl->steps_done(), " needs music frame ",
            impl->steps_done() + 1, " and ", impl->music_frames(), " frames have arrived"));
      }
      impls.push_back(impl);
    }
    if (impls.empty()) return absl::OkStatus();
    ScopedIntraOpThreads threads(options_.intra_op_threads);
    std::vector<GptStepInput> inputs;
    for (auto* impl : impls) inputs.push_back(impl->NextInput(info_.block_size));
    ASSIGN_OR_RETURN(model::GptStepOutput logits, engine_->Step(inputs));
    try {
      c10::InferenceMode inference_mode;
      // Greedy as the reference: top-1 of the softmax (which can only differ from the argmax of
      // the logits when probabilities round to a tie; doing the same keeps codes identical).
      torch::Tensor up =
          std::get<1>(torch::topk(torch::softmax(logits.logits_up, -1), 1, -1)).view(-1);
      torch::Tensor down =
          std::get<1>(torch::topk(torch::softmax(logits.logits_down, -1), 1, -1)).view(-1);
      const torch::Tensor rows_up = logits.logits_up.contiguous();      // (B, V_up)
      const torch::Tensor rows_down = logits.logits_down.contiguous();  // (B, V_down)
      for (size_t i = 0; i < impls.size(); ++i) {
        const SamplingOptions& sampling = impls[i]->sampling();
        int64_t code_up = up[i].item<int64_t>(), code_down = down[i].item<int64_t>();
        if (sampling.temperature > 0) {
          const int64_t step = impls[i]->steps_done();
          const int64_t v_up = rows_up.size(1), v_down = rows_down.size(1);
          code_up = SampleCode(absl::MakeConstSpan(rows_up.data_ptr<float>() + i * v_up, v_up),
                               sampling, SamplingUniform(sampling.seed, step, 0));
          code_down =
              SampleCode(absl::MakeConstSpan(rows_down.data_ptr<float>() + i * v_down, v_down),
                         sampling, SamplingUniform(sampling.seed, step, 1));
        }
        impls[i]->Append(code_up, code_down, info_.block_size);
      }
    } catch (const c10::Error& e) {
      return absl::InternalError(absl::StrCat("Step: ", e.what_without_backtrace()));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<DanceCodes> Generate(absl::Span<const float> music, int64_t num_frames,
                                      const SessionOptions& options) const override {
    if (num_frames < 2) {
      return absl::InvalidArgumentError(
          absl::StrCat("music has ", num_frames, " frames; generation needs at least 2"));
    }
    if (static_cast<int64_t>(music.size()) != num_frames * kMusicFeatureDim) {
      return absl::InvalidArgumentError(absl::StrCat(
          "music has ", music.size(), " floats, expected ", num_frames, " x ", kMusicFeatureDim));
    }
    ASSIGN_OR_RETURN(std::unique_ptr<GenerationSession> session, NewSession(options));
    RETURN_IF_ERROR(session->AppendMusic(music));
    session->EndOfMusic();
    GenerationSession* one[] = {session.get()};
    while (!session->Finished()) RETURN_IF_ERROR(Step(one));
    return session->codes();
  }

  absl::StatusOr<std::vector<float>> DecodeJoints(const DanceCodes& codes) const override {
    ASSIGN_OR_RETURN(std::vector<float> pose, DecodeModelSpace(codes.up, codes.down));
    std::vector<float> joints(pose.size());
    float root[3] = {0, 0, 0};
    model::ModelSpaceToWorld(pose.data(), static_cast<int64_t>(pose.size() / kPoseChannels), root,
                             joints.data());
    return joints;
  }

  int64_t decode_context_codes() const override { return decode_context_; }

  void LimitCallingThreadIntraOpThreads(int threads) const override {
    if (options_.intra_op_threads > 0 || threads <= 0) return;  // every call sets its own count
    SetCallingThreadOmpThreads(threads);
  }

  absl::StatusOr<std::vector<float>> DecodeModelSpace(
      absl::Span<const int64_t> up, absl::Span<const int64_t> down) const override {
    if (up.size() != down.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("codes: ", up.size(), " up and ", down.size(), " down codes"));
    }
    if (up.empty()) return absl::InvalidArgumentError("codes: no codes to decode");
    RETURN_IF_ERROR(CheckCodes(up, info_.codebook_size_up, "up"));
    RETURN_IF_ERROR(CheckCodes(down, info_.codebook_size_down, "down"));
    ScopedIntraOpThreads threads(options_.intra_op_threads);
    try {
      c10::InferenceMode inference_mode;
      const int64_t n = static_cast<int64_t>(up.size());
      torch::Tensor codes_up =
          torch::from_blob(const_cast<int64_t*>(up.data()), {1, n}, torch::kLong);
      torch::Tensor codes_down =
          torch::from_blob(const_cast<int64_t*>(down.data()), {1, n}, torch::kLong);
      model::SepVQVAER vqvae = model_.vqvae;  // a holder copy: forward passes are not const
      torch::Tensor pose = vqvae->Decode(codes_up, codes_down).contiguous();  // (1, 8n, 72)
      const float* data = pose.data_ptr<float>();
      return std::vector<float>(data, data + pose.numel());
    } catch (const c10::Error& e) {
      return absl::InternalError(absl::StrCat("decode: ", e.what_without_backtrace()));
    }
  }

 private:
  DanceModelImpl() = default;

  // Bone lengths: the medians over the decode of 32 codes spread over both codebooks (256
  // frames). A model whose decode has a degenerate bone (a random model can) gets the canonical
  // SMPL lengths instead, so that rotation outputs still work.
  motion::RestSkeleton MedianSkeleton() const {
    constexpr int64_t kCodes = 32;
    DanceCodes codes;
    for (int64_t k = 0; k < kCodes; ++k) {
      codes.up.push_back((k * 7919) % info_.codebook_size_up);
      codes.down.push_back((k * 104729 + 3) % info_.codebook_size_down);
    }
    absl::StatusOr<std::vector<float>> joints = DecodeJoints(codes);
    if (joints.ok()) {
      absl::StatusOr<motion::RestSkeleton> skeleton = motion::EstimateRestSkeleton(
          *joints, static_cast<int64_t>(joints->size()) / kPoseChannels);
      if (skeleton.ok()) return *skeleton;
    }
    std::array<double, kNumJoints> lengths{};
    for (int j = 1; j < kNumJoints; ++j) lengths[j] = motion::SmplRestSkeleton().BoneLength(j);
    return motion::MakeRestSkeleton(lengths);
  }

  LoadOptions options_;
  model::BailandoModel model_;
  std::unique_ptr<model::GptStepEngine> engine_;
  ModelInfo info_;
  int64_t decode_context_ = 0;
};

}  // namespace

absl::StatusOr<std::shared_ptr<DanceModel>> DanceModel::Load(const std::string& model_dir,
                                                             const LoadOptions& options) {
  try {
    ASSIGN_OR_RETURN(std::shared_ptr<DanceModelImpl> impl,
                     DanceModelImpl::Create(model_dir, options));
    return std::shared_ptr<DanceModel>(std::move(impl));
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat(model_dir, ": ", e.what_without_backtrace()));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(model_dir, ": ", e.what()));
  }
}

}  // namespace bailando
