// Face drawing per frame (viz::RenderFaceDrawing, Cairo, antialiased Beziers) at 512 x 512 for the
// animation (a frame per video frame), with and without a hair layer, against the old OpenCV
// polyline overlay (viz::DrawShape on a white frame) measured in the same run as the baseline.
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>

#include "expcap/samples/synthetic.h"
#include "expcap/viz/draw_shape.h"
#include "expcap/viz/face_drawing.h"

namespace {

using namespace expcap;

landmarks::Shape Face() { return samples::MeanNeutralShape() * 100.0; }

void BM_RenderFaceDrawing512(benchmark::State& state) {
  const landmarks::Shape s = Face();
  viz::FaceDrawingOptions o;
  viz::FaceDrawingExtras extras;
  extras.page_from_shape = viz::FitPageFromShape(s, o);
  for (auto _ : state) benchmark::DoNotOptimize(viz::RenderFaceDrawing(s, o, extras).data);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderFaceDrawing512)->Unit(benchmark::kMillisecond);

void BM_RenderFaceDrawing512WithHair(benchmark::State& state) {
  const landmarks::Shape s = Face();
  viz::FaceDrawingOptions o;
  viz::FaceDrawingExtras extras;
  viz::MaskLayer hair;
  hair.mask = cv::Mat(200, 260, CV_8U, cv::Scalar(0));
  cv::ellipse(hair.mask, {130, 120}, {120, 90}, 0, 180, 360, cv::Scalar(255), cv::FILLED);
  hair.shape_from_mask << 1, 0, -130, 0, 1, -170;
  extras.hair = hair;
  extras.page_from_shape = viz::FitPageFromShape(s, o, hair);
  for (auto _ : state) benchmark::DoNotOptimize(viz::RenderFaceDrawing(s, o, extras).data);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderFaceDrawing512WithHair)->Unit(benchmark::kMillisecond);

// Baseline: OpenCV antialiased polylines between the points (no curves), same page and transform.
void BM_OpenCvPolylines512(benchmark::State& state) {
  const landmarks::Shape s = Face();
  viz::FaceDrawingOptions o;
  const landmarks::Shape page = landmarks::Apply(viz::FitPageFromShape(s, o), s);
  viz::DrawShapeOptions d;
  d.points = false;
  d.line_width = 6;
  d.colour = cv::Scalar(0, 0, 0);
  for (auto _ : state) {
    cv::Mat frame(512, 512, CV_8UC3, cv::Scalar(255, 255, 255));
    viz::DrawShape(frame, page, d);
    benchmark::DoNotOptimize(frame.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_OpenCvPolylines512)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
