"""PyTorch (CPU, eager, 1 thread) baseline for the Basic Locomotion reward, driven by
`curricullm bench kernel` (bench/kernel_bench.cpp), which writes the state columns and reads
back the rewards and the timings.

Two layouts of the same reward are timed:
  isaac: one (N, width) tensor per variable, indexed [:, k] and reduced over dim 1 -- how Isaac
         Lab / legged_gym reward code (and the paper's official code) is written;
  soa:   the (C, N) columns of the C++ batch, each variable a slice of rows -- contiguous rows,
         the most favourable layout for eager PyTorch.
Input: --data FILE holds the (C x N) float32 columns, column after column; --layout is a JSON
object {variable: [first_column, width]} derived from the env's schema, so no column index is
typed here. Output: both layouts' N rewards (float32, isaac then soa) in --out, and one JSON line
on stdout: {"torch_envs_per_s": isaac, "torch_soa_envs_per_s": soa, "torch_version", "threads"}.
"""
import argparse
import json
import statistics
import time

import torch

W_LIN_VEL_X, W_LIN_VEL_Y, W_YAW_RATE = 0.2, 0.2, 0.4
W_ORIENTATION, W_HEIGHT, W_TORQUE, W_ALIVE = 0.1, 0.05, 0.05, 1.0


def reward_isaac(v):
    """v: {name: (N, width) tensor}."""
    return (-W_LIN_VEL_X * (v["command"][:, 0] - v["base_lin_vel"][:, 0]).abs()
            - W_LIN_VEL_Y * (v["command"][:, 1] - v["base_lin_vel"][:, 1]).abs()
            - W_YAW_RATE * (v["command"][:, 2] - v["base_ang_vel"][:, 2]).abs()
            - W_ORIENTATION * v["nonflat_base_orientation"][:, 0].abs()
            - W_HEIGHT * v["base_height_diff"][:, 0].abs()
            - W_TORQUE * v["torques"].abs().sum(dim=1)
            + W_ALIVE * v["is_alive"][:, 0])


def reward_soa(v):
    """v: {name: (width, N) tensor}, rows of the (C, N) columns."""
    return (-W_LIN_VEL_X * (v["command"][0] - v["base_lin_vel"][0]).abs()
            - W_LIN_VEL_Y * (v["command"][1] - v["base_lin_vel"][1]).abs()
            - W_YAW_RATE * (v["command"][2] - v["base_ang_vel"][2]).abs()
            - W_ORIENTATION * v["nonflat_base_orientation"][0].abs()
            - W_HEIGHT * v["base_height_diff"][0].abs()
            - W_TORQUE * v["torques"].abs().sum(dim=0)
            + W_ALIVE * v["is_alive"][0])


def envs_per_s(fn, v, rows, min_seconds):
    """Median time per call over batches of ~0.2 ms (as on the C++ side: on a shared machine,
    few short batches absorb another process's time slice)."""
    for _ in range(5):
        fn(v)
    best = float("inf")
    for _ in range(20):
        t0 = time.perf_counter()
        fn(v)
        best = min(best, time.perf_counter() - t0)
    calls = max(1, int(2e-4 / best))
    per_call = []
    deadline = time.perf_counter() + min_seconds
    while time.perf_counter() < deadline or len(per_call) < 7:
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(v)
        per_call.append((time.perf_counter() - t0) / calls)
    return rows / statistics.median(per_call)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--rows", type=int, required=True)
    parser.add_argument("--columns", type=int, required=True)
    parser.add_argument("--layout", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--min-seconds", type=float, default=0.5)
    args = parser.parse_args()

    torch.set_num_threads(1)
    layout = json.loads(args.layout)
    with open(args.data, "rb") as f:
        raw = bytearray(f.read())
    x = torch.frombuffer(raw, dtype=torch.float32).reshape(args.columns, args.rows)
    soa = {name: x[first:first + width] for name, (first, width) in layout.items()}
    isaac = {name: rows.t().contiguous() for name, rows in soa.items()}

    with torch.inference_mode():
        isaac_rate = envs_per_s(reward_isaac, isaac, args.rows, args.min_seconds)
        soa_rate = envs_per_s(reward_soa, soa, args.rows, args.min_seconds)
        rewards = torch.cat([reward_isaac(isaac), reward_soa(soa)])
    with open(args.out, "wb") as f:
        f.write(rewards.contiguous().numpy().tobytes())
    print(json.dumps({"torch_envs_per_s": isaac_rate, "torch_soa_envs_per_s": soa_rate,
                      "torch_version": torch.__version__, "threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
