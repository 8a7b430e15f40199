// Path geometry and polyline CSV files (every bad-row class names the line and the column).
#include "cdpr/control/path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cdpr/core/units.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::control {
namespace {

using Vec = Eigen::Vector2d;

std::string csv_error(const std::string& text) {
  auto r = parse_polyline_csv(text, "p.csv");
  return r ? std::string() : r.error().message;
}

TEST(PathCsv, ReadsPointsWithBlankLinesSpacesAndCrlf) {
  auto r = parse_polyline_csv("x_mm,y_mm\r\n100, 200\r\n\n  150.5 ,-2e1\n+3,4", "p.csv");
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0], Vec(100, 200));
  EXPECT_EQ((*r)[1], Vec(150.5, -20));
  EXPECT_EQ((*r)[2], Vec(3, 4));
}

TEST(PathCsv, BadRowsNameLineAndColumn) {
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,2\n3,abc\n"), "p.csv:3: column y_mm: expected a finite number, got 'abc'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,2\n\n12abc,3\n"), "p.csv:4: column x_mm: expected a finite number, got '12abc'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n,3\n"), "p.csv:2: column x_mm: expected a finite number, got ''");
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,nan\n"), "p.csv:2: column y_mm: expected a finite number, got 'nan'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,inf\n"), "p.csv:2: column y_mm: expected a finite number, got 'inf'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,1e999\n"), "p.csv:2: column y_mm: expected a finite number, got '1e999'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n1,2,3\n"), "p.csv:2: expected 2 columns (x_mm,y_mm), got 3");
  EXPECT_EQ(csv_error("x_mm,y_mm\n5\n"), "p.csv:2: expected 2 columns (x_mm,y_mm), got 1");
  EXPECT_EQ(csv_error(std::string("x_mm,y_mm\n1,\0\n", 15)), "p.csv:2: binary data (NUL byte) in a CSV file");
}

TEST(PathCsv, HeaderAndEmptyFiles) {
  EXPECT_EQ(csv_error("1,2\n3,4\n"), "p.csv:1: expected the header 'x_mm,y_mm', got '1,2'");
  EXPECT_EQ(csv_error("y_mm,x_mm\n1,2\n"), "p.csv:1: expected the header 'x_mm,y_mm', got 'y_mm,x_mm'");
  EXPECT_EQ(csv_error(""), "p.csv: empty file, expected the header 'x_mm,y_mm'");
  EXPECT_EQ(csv_error("\n\n"), "p.csv: empty file, expected the header 'x_mm,y_mm'");
  EXPECT_EQ(csv_error("x_mm,y_mm\n"), "p.csv: no points after the header");
  const std::string long_line(500, 'z');
  EXPECT_EQ(csv_error(long_line), "p.csv:1: expected the header 'x_mm,y_mm', got '" + long_line.substr(0, 40) + "...'");
}

TEST(PathCsv, Files) {
  const cdpr::test::TempDir tmp("cdpr_path_test_");
  const std::filesystem::path& dir = tmp.path();
  const std::string good = (dir / "good.csv").string();
  std::ofstream(good) << "x_mm,y_mm\n100,100\n200,150\n";
  auto r = read_polyline_csv(good);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->size(), 2u);
  const std::string bad = (dir / "bad.csv").string();
  std::ofstream(bad) << "x_mm,y_mm\n100,100\n200;150\n";
  EXPECT_EQ(read_polyline_csv(bad).error().message, bad + ":3: expected 2 columns (x_mm,y_mm), got 1");
  EXPECT_NE(read_polyline_csv((dir / "missing.csv").string()).error().message.find("missing.csv: cannot open"),
            std::string::npos);
  EXPECT_EQ(read_polyline_csv(dir.string()).error().message, dir.string() + ": is a directory, expected a CSV file");
}

TEST(Path, LineGeometry) {
  const Path p = make_line(Vec(0, 0), Vec(30, 40));
  ASSERT_EQ(p.pieces.size(), 1u);
  EXPECT_DOUBLE_EQ(p.length_mm(), 50.0);
  EXPECT_TRUE(p.point(25).isApprox(Vec(15, 20)));
  EXPECT_EQ(p.point(-1), Vec(0, 0));
  EXPECT_EQ(p.point(99), Vec(30, 40));
  EXPECT_TRUE(p.pieces[0].tangent(0).isApprox(Vec(0.6, 0.8)));
  EXPECT_NEAR(p.pieces[0].distance_mm(Vec(-8, 6), 0, 50), 0.0 + 10.0, 1e-12);  // perpendicular at s = 0
  EXPECT_NEAR(p.pieces[0].distance_mm(Vec(15 + 8, 20 - 6), 0, 50), 10.0, 1e-12);
  // Restricted to a part: distance to that part's nearest end.
  EXPECT_NEAR(p.pieces[0].distance_mm(Vec(30, 40), 0, 25), 25.0, 1e-12);
  EXPECT_TRUE(make_line(Vec(1, 1), Vec(1, 1)).pieces.empty());
}

TEST(Path, CircleGeometry) {
  auto c = make_circle(Vec(100, 100), 50, kPi / 2, -kPi);  // half turn, decreasing angle
  ASSERT_TRUE(c);
  const PathPiece& arc = c->pieces[0];
  EXPECT_NEAR(c->length_mm(), 50 * kPi, 1e-12);
  EXPECT_TRUE(c->start_mm.isApprox(Vec(100, 150)));
  EXPECT_TRUE(c->end_mm().isApprox(Vec(100, 50)));
  EXPECT_TRUE(c->point(25 * kPi).isApprox(Vec(150, 100)));
  EXPECT_TRUE(arc.tangent(0).isApprox(Vec(1, 0)));
  EXPECT_NEAR(arc.distance_mm(Vec(160, 100), 0, c->length_mm()), 10.0, 1e-12);
  // The other side of the circle is not part of this half: nearest end instead.
  EXPECT_NEAR(arc.distance_mm(Vec(40, 100), 0, c->length_mm()), std::hypot(60.0, 50.0), 1e-9);
  auto full = make_circle(Vec(0, 0), 10);
  ASSERT_TRUE(full);
  EXPECT_EQ(full->end_mm(), full->start_mm);
  EXPECT_FALSE(make_circle(Vec(0, 0), 0));
  EXPECT_FALSE(make_circle(Vec(0, 0), -5));
  EXPECT_FALSE(make_circle(Vec(0, 0), 5, 0, 0));
  EXPECT_FALSE(make_circle(Vec(0, std::nan("")), 5));
}

TEST(Path, SquarePolylineAndApproach) {
  auto sq = make_square(Vec(500, 400), 100);
  ASSERT_TRUE(sq);
  ASSERT_EQ(sq->pieces.size(), 4u);
  EXPECT_EQ(sq->start_mm, Vec(450, 350));
  EXPECT_EQ(sq->pieces[0].end_mm, Vec(550, 350));
  EXPECT_EQ(sq->end_mm(), sq->start_mm);
  EXPECT_DOUBLE_EQ(sq->length_mm(), 400.0);
  EXPECT_EQ(sq->name, "square");
  EXPECT_FALSE(make_square(Vec(0, 0), 0));
  auto rotated = make_square(Vec(0, 0), 2, kPi / 4);
  ASSERT_TRUE(rotated);
  EXPECT_TRUE(rotated->start_mm.isApprox(Vec(0, -std::sqrt(2.0))));

  auto poly = make_polyline({Vec(0, 0), Vec(0, 0), Vec(10, 0), Vec(10, 10)});
  ASSERT_TRUE(poly);
  EXPECT_EQ(poly->pieces.size(), 2u);  // the duplicate is dropped
  EXPECT_FALSE(make_polyline({Vec(1, 1), Vec(1, 1)}));
  EXPECT_FALSE(make_polyline({Vec(1, 1), Vec(1, std::nan(""))}));

  const Path a = with_approach(Vec(-10, 0), *poly);
  ASSERT_EQ(a.pieces.size(), 3u);
  EXPECT_EQ(a.start_mm, Vec(-10, 0));
  EXPECT_EQ(a.name, "polyline");
  EXPECT_EQ(with_approach(Vec(0, 0), *poly).pieces.size(), 2u);
  const auto loc = a.locate(15);
  EXPECT_EQ(loc.piece, 1u);
  EXPECT_DOUBLE_EQ(loc.s_mm, 5.0);
}

}  // namespace
}  // namespace cdpr::control
