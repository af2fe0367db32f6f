// The bailando.v1.DanceService callback service: creates a reactor per RPC; the unary RPCs that
// need the featurizer pool (ExtractFeatures, ExportDance) finish from it, never on a gRPC thread.
#pragma once

#include <grpcpp/grpcpp.h>

#include "bailando/v1/dance.grpc.pb.h"
#include "service/service_context.h"

namespace bailando::service {

class DanceServiceImpl final : public v1::DanceService::CallbackService {
 public:
  explicit DanceServiceImpl(ServiceContext* context) : context_(context) {}

  grpc::ServerBidiReactor<v1::GenerateRequest, v1::GenerateResponse>* Generate(
      grpc::CallbackServerContext* context) override;
  grpc::ServerWriteReactor<v1::GenerateResponse>* GenerateFromAudio(
      grpc::CallbackServerContext* context, const v1::GenerateFromAudioRequest* request) override;
  grpc::ServerUnaryReactor* ExtractFeatures(grpc::CallbackServerContext* context,
                                            const v1::ExtractFeaturesRequest* request,
                                            v1::ExtractFeaturesResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const v1::GetModelInfoRequest* request,
                                         v1::GetModelInfoResponse* response) override;
  grpc::ServerUnaryReactor* ListModels(grpc::CallbackServerContext* context,
                                       const v1::ListModelsRequest* request,
                                       v1::ListModelsResponse* response) override;
  grpc::ServerUnaryReactor* ExportDance(grpc::CallbackServerContext* context,
                                        const v1::ExportDanceRequest* request,
                                        v1::ExportDanceResponse* response) override;

 private:
  ServiceContext* const context_;
};

// The server's version string (GetModelInfo.server_version).
const char* ServerVersion();

}  // namespace bailando::service
