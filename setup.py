"""Builds the compiled part of the Python package, mvfilter._core, with the project's CMake
(pyproject.toml holds the package's metadata). The library is linked in statically, so the
package needs no mvfilter installation, only the Debian libraries it links (OpenCV, Ceres)."""
import os
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build_dir = Path(self.build_temp).resolve() / "cmake"
        build_dir.mkdir(parents=True, exist_ok=True)
        configure = [
            "cmake", "-S", str(ROOT), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
            "-DMVFILTER_BUILD_PYTHON=ON", "-DMVFILTER_BUILD_TESTS=OFF",
            "-DMVFILTER_BUILD_EXAMPLES=OFF", "-DMVFILTER_BUILD_BENCHMARKS=OFF",
            f"-DPython_EXECUTABLE={sys.executable}",
        ]
        subprocess.run(configure, check=True)
        jobs = str(os.cpu_count() or 1)
        subprocess.run(["cmake", "--build", str(build_dir), "--target", "mvfilter_python",
                        "-j", jobs], check=True)
        built = next((build_dir / "python" / "mvfilter").glob("_core*.so"))
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        self.copy_file(str(built), str(target))


setup(ext_modules=[Extension("mvfilter._core", sources=[])], cmdclass={"build_ext": CMakeBuild})
