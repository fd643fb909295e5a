"""Learning object orientation constraints and guiding constraints for narrow passages from one
demonstration (Li & Berenson, ISRR 2016), as a PyBullet robot-execution pipeline for any arm."""
from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent

setup(
    name="lfd-narrow-passages",
    version="0.1.0",
    description="Guiding constraints for narrow passages from one demonstration (Li & Berenson 2016): learn, plan and execute on PyBullet robots",
    long_description=(HERE / "README.md").read_text(encoding="utf-8"),
    long_description_content_type="text/markdown",
    python_requires=">=3.11",
    packages=find_packages(include=["pipeline", "pipeline.*", "robots", "robots.*", "tasks", "tasks.*", "mocap_io"]),
    package_data={
        "tasks": ["*/task.toml", "*/demo*.csv", "*/demo_truth.json", "models/*.obj", "examples/*/*", "beyond/*/*.toml",
                  "beyond/README.md"],
        "robots": ["*.toml", "data/*.json", "data/*.npz"],
        "pipeline.benchmarks": ["data/*.json"],
        "tasks.templates": ["*.toml"],
    },
    include_package_data=True,
    install_requires=[
        "pybullet>=3.2.5",
        "numpy>=1.24",
        "scipy>=1.10",
        "toppra>=0.6",
        "ruckig>=0.12",
        "opencv-python-headless>=4.8",
        "imageio-ffmpeg>=0.5",
        "filterpy>=1.4.5",
        "pandas>=2.0",
        "example-robot-data>=4.1",
        "matplotlib>=3.7",
        "ompl>=2.0",
        "distributed>=2024.1",
        "pyarrow>=14",
        "polars>=1.0",
        "tqdm>=4.60",
        "pyyaml>=6",
        "tomlkit>=0.12",
        "rosbags>=0.10",
        "c3d>=0.5",
        "rerun-sdk>=0.46",
        "trimesh>=4.0",
        "rtree>=1.0",
        "coacd>=1.0.5",
        "pin>=3.0",
        "pycollada>=0.7",
    ],
    extras_require={
        "test": ["pytest>=7", "hypothesis>=6.80", "playwright>=1.40", "sstsr>=4", "manifold3d>=2.3"],
        "bench": ["cvxpy>=1.3"],
        "dev": ["pytest>=7", "hypothesis>=6.80", "playwright>=1.40", "sstsr>=4", "cvxpy>=1.3", "manifold3d>=2.3"],
    },
    entry_points={
        "console_scripts": [
            "lfd-run = pipeline.cli.run_task:main",
            "lfd-learn = pipeline.cli.learn:main",
            "lfd-plan = pipeline.cli.plan:main",
            "lfd-export-tsr = pipeline.cli.export_tsr:main",
            "lfd-export-trajectory = pipeline.cli.export_trajectory:main",
            "lfd-show = pipeline.cli.show_task:main",
            "lfd-new-task = pipeline.cli.new_task:main",
            "lfd-place-robot = pipeline.cli.place_robot:main",
            "lfd-make-demos = pipeline.cli.make_demos:main",
            "lfd-collision-pairs = pipeline.cli.collision_pairs:main",
            "lfd-benchmark = pipeline.benchmarks.cli.benchmark:main",
            "lfd-mocap = mocap_io.__main__:main",
        ],
    },
)
