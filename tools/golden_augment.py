#!/usr/bin/env python3
"""Golden values for the photometric augmentations (docs/reference-behaviour.md §Augmentation).

Re-states torchvision's tensor code path for uint8 images (functional_tensor._blend,
rgb_to_grayscale, adjust_brightness/contrast/saturation) with plain torch ops, so only torch is
needed. Writes tests/fixtures/augment/*.npy (HWC float32) for tests/test_data_augment.cpp.
"""
import os
import numpy as np
import torch

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "augment")


def blend(img1, img2, ratio):
    ratio = float(ratio)
    return (ratio * img1 + (1.0 - ratio) * img2).clamp(0, 255.0).to(img1.dtype)


def grey(img):
    r, g, b = img.unbind(dim=-3)
    return (0.2989 * r + 0.587 * g + 0.114 * b).to(img.dtype).unsqueeze(dim=-3)


def brightness(img, f):
    return blend(img, torch.zeros_like(img), f)


def contrast(img, f):
    mean = torch.mean(grey(img).to(torch.float32), dim=(-3, -2, -1), keepdim=True)
    return blend(img, mean, f)


def saturation(img, f):
    return blend(img, grey(img), f)


def save(name, chw_uint8):
    arr = chw_uint8.permute(1, 2, 0).contiguous().numpy().astype(np.float32)
    np.save(os.path.join(OUT, name + ".npy"), arr)


def main():
    os.makedirs(OUT, exist_ok=True)
    g = torch.Generator().manual_seed(1234)
    img = torch.randint(0, 256, (3, 7, 9), generator=g, dtype=torch.uint8)
    img[:, 0, 0] = 255  # saturate a pixel so clamping is exercised
    img[:, 0, 1] = 0
    # factors as the reference draws them: float32 (max - min) * U + min
    u = torch.rand(3, generator=g)
    f = (1.2 - 0.8) * u + 0.8
    np.save(os.path.join(OUT, "factors.npy"), f.numpy().astype(np.float32))
    save("input", img)
    save("brightness", brightness(img.clone(), f[0]))
    save("contrast", contrast(img.clone(), f[1]))
    save("saturation", saturation(img.clone(), f[2]))
    save("all", saturation(contrast(brightness(img.clone(), f[0]), f[1]), f[2]))
    # extreme factors to exercise the clamp at 255 and 0
    save("brightness_1p2", brightness(img.clone(), torch.tensor(1.2, dtype=torch.float32)))
    save("contrast_0p8", contrast(img.clone(), torch.tensor(0.8, dtype=torch.float32)))


if __name__ == "__main__":
    main()
