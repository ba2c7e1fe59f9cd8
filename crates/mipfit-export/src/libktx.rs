//! A small safe wrapper over libktx (KTX-Software 4.0, C/C++, from the crates.io crate
//! `libktx-rs-sys`): create a KTX2 texture from 8-bit levels, encode it UASTC (with optional
//! RDO), supercompress it with zstd, write it to memory; read one back and decode UASTC to RGBA8.
//!
//! Why libktx and why here: no pure-Rust crate encodes UASTC; libktx (which embeds Binomial's
//! basisu encoder and transcoder) is the Khronos reference writer of `KHR_texture_basisu` files,
//! and `libktx-rs-sys` ships the very KTX-Software 4.0 sources from which
//! `tools/ktx/build-ktx2check.sh` builds our validator. Its safe crate (`libktx-rs`) exposes
//! neither UASTC nor zstd, so the few calls needed are wrapped here, once; every `unsafe`
//! block of mipfit-export is in this file. Each wrapper checks libktx's result code, and
//! [`Texture`] owns its `ktxTexture2` (destroyed on drop).
//!
//! Determinism: the encoder runs on one thread (`threadCount = 1`, RDO without threads), so
//! the same levels give the same bytes.

use std::ffi::{c_void, CStr, CString};

use libktx_rs_sys as sys;

extern "C" {
    /// libc's `free`: `WriteToMemory` returns a `malloc`ed buffer.
    fn free(p: *mut c_void);
}

/// The text of a libktx error code.
fn error_text(code: sys::ktx_error_code_e) -> String {
    // SAFETY: ktxErrorString returns a static NUL-terminated string for every code.
    let s = unsafe { sys::ktxErrorString(code) };
    if s.is_null() {
        return format!("libktx error {code}");
    }
    // SAFETY: non-null, static, NUL-terminated (above).
    unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
}

fn check(code: sys::ktx_error_code_e, what: &str) -> Result<(), String> {
    if code == sys::ktx_error_code_e_KTX_SUCCESS {
        Ok(())
    } else {
        Err(format!("{what}: {}", error_text(code)))
    }
}

/// An owned `ktxTexture2`.
pub struct Texture(*mut sys::ktxTexture2);

impl Drop for Texture {
    fn drop(&mut self) {
        // SAFETY: self.0 is a live texture created by libktx; its vtbl's Destroy frees it.
        unsafe {
            if let Some(destroy) = (*(*self.0).vtbl).Destroy {
                destroy(self.0 as *mut sys::ktxTexture);
            }
        }
    }
}

impl Texture {
    /// A 2-D texture of `levels.len()` levels in `vk_format` (8-bit UNORM, `texel_bytes` per
    /// texel), level `l` being `levels[l]`, tightly packed rows of `max(1, width >> l)` texels.
    pub fn from_levels(
        vk_format: u32,
        texel_bytes: usize,
        width: u32,
        height: u32,
        levels: &[Vec<u8>],
    ) -> Result<Texture, String> {
        let mut info = sys::ktxTextureCreateInfo {
            glInternalformat: 0,
            vkFormat: vk_format,
            pDfd: std::ptr::null_mut(),
            baseWidth: width,
            baseHeight: height,
            baseDepth: 1,
            numDimensions: 2,
            numLevels: levels.len() as u32,
            numLayers: 1,
            numFaces: 1,
            isArray: false,
            generateMipmaps: false,
        };
        let mut ptr: *mut sys::ktxTexture2 = std::ptr::null_mut();
        // SAFETY: info is a valid create-info; ptr receives the new texture.
        check(
            unsafe {
                sys::ktxTexture2_Create(
                    &mut info,
                    sys::ktxTextureCreateStorageEnum_KTX_TEXTURE_CREATE_ALLOC_STORAGE,
                    &mut ptr,
                )
            },
            "create texture",
        )?;
        let tex = Texture(ptr);
        for (l, data) in levels.iter().enumerate() {
            let w = (width >> l).max(1) as usize;
            let h = (height >> l).max(1) as usize;
            if data.len() != w * h * texel_bytes {
                return Err(format!("level {l}: {} bytes for {w}x{h}", data.len()));
            }
            // SAFETY: tex is live; data is a readable slice of data.len() bytes, which libktx
            // copies into its storage after checking the size against the level's.
            let code = unsafe {
                let set = (*(*tex.0).vtbl)
                    .SetImageFromMemory
                    .ok_or("libktx has no SetImageFromMemory")?;
                set(
                    tex.0 as *mut sys::ktxTexture,
                    l as u32,
                    0,
                    0,
                    data.as_ptr(),
                    data.len(),
                )
            };
            check(code, "set level")?;
        }
        Ok(tex)
    }

    /// Adds a key/value entry (the value is written NUL-terminated).
    pub fn set_kv(&mut self, key: &str, value: &str) -> Result<(), String> {
        let key = CString::new(key).map_err(|e| e.to_string())?;
        let value = CString::new(value).map_err(|e| e.to_string())?;
        let bytes = value.as_bytes_with_nul();
        // SAFETY: tex is live; key and value are valid NUL-terminated buffers that libktx copies.
        check(
            unsafe {
                sys::ktxHashList_AddKVPair(
                    &mut (*self.0).kvDataHead,
                    key.as_ptr(),
                    bytes.len() as u32,
                    bytes.as_ptr() as *const c_void,
                )
            },
            "add key/value",
        )
    }

    /// Encodes the texture UASTC (default level), with UASTC RDO when `rdo`; one thread.
    pub fn compress_uastc(&mut self, rdo: bool) -> Result<(), String> {
        // SAFETY: ktxBasisParams is plain data; all-zero is its "defaults" state.
        let mut params: sys::ktxBasisParams = unsafe { std::mem::zeroed() };
        params.structSize = std::mem::size_of::<sys::ktxBasisParams>() as u32;
        params.uastc = true;
        params.threadCount = 1;
        params.uastcFlags = sys::ktx_pack_uastc_flag_bits_e_KTX_PACK_UASTC_LEVEL_DEFAULT;
        params.uastcRDO = rdo;
        params.uastcRDONoMultithreading = true;
        // SAFETY: tex is live; params is initialized with its size.
        check(
            unsafe { sys::ktxTexture2_CompressBasisEx(self.0, &mut params) },
            "UASTC encode",
        )
    }

    /// Supercompresses the levels with zstd at `level` (1–22).
    pub fn deflate_zstd(&mut self, level: u32) -> Result<(), String> {
        // SAFETY: tex is live.
        check(
            unsafe { sys::ktxTexture2_DeflateZstd(self.0, level) },
            "zstd supercompression",
        )
    }

    /// The KTX2 file.
    pub fn write_to_memory(&mut self) -> Result<Vec<u8>, String> {
        let mut bytes: *mut u8 = std::ptr::null_mut();
        let mut size: usize = 0;
        // SAFETY: tex is live; libktx sorts its own list; the output buffer is malloc'ed by
        // libktx, copied here and freed with libc's free.
        unsafe {
            check(
                sys::ktxHashList_Sort(&mut (*self.0).kvDataHead),
                "sort key/value data",
            )?;
            let write = (*(*self.0).vtbl)
                .WriteToMemory
                .ok_or("libktx has no WriteToMemory")?;
            check(
                write(self.0 as *mut sys::ktxTexture, &mut bytes, &mut size),
                "write",
            )?;
            if bytes.is_null() {
                return Err("write returned no data".into());
            }
            let out = std::slice::from_raw_parts(bytes, size).to_vec();
            free(bytes as *mut c_void);
            Ok(out)
        }
    }

    /// Reads a KTX2 file with its level data (zstd inflated).
    pub fn from_memory(bytes: &[u8]) -> Result<Texture, String> {
        let mut ptr: *mut sys::ktxTexture2 = std::ptr::null_mut();
        // SAFETY: bytes is a readable buffer of bytes.len() bytes; libktx copies what it keeps.
        check(
            unsafe {
                sys::ktxTexture2_CreateFromMemory(
                    bytes.as_ptr(),
                    bytes.len(),
                    sys::ktxTextureCreateFlagBits_KTX_TEXTURE_CREATE_LOAD_IMAGE_DATA_BIT,
                    &mut ptr,
                )
            },
            "read",
        )?;
        Ok(Texture(ptr))
    }

    /// True for a Basis Universal (UASTC or ETC1S) texture.
    pub fn needs_transcoding(&self) -> bool {
        // SAFETY: tex is live.
        unsafe { sys::ktxTexture2_NeedsTranscoding(self.0) }
    }

    /// Decodes a UASTC texture to RGBA8 in place.
    pub fn transcode_rgba8(&mut self) -> Result<(), String> {
        // SAFETY: tex is live.
        check(
            unsafe {
                sys::ktxTexture2_TranscodeBasis(self.0, sys::ktx_transcode_fmt_e_KTX_TTF_RGBA32, 0)
            },
            "UASTC decode",
        )
    }

    /// (width, height, levels) of the base level.
    pub fn dims(&self) -> (u32, u32, u32) {
        // SAFETY: tex is live.
        unsafe {
            (
                (*self.0).baseWidth,
                (*self.0).baseHeight,
                (*self.0).numLevels,
            )
        }
    }

    /// The bytes of `level` (`bytes` per texel), after [`Texture::transcode_rgba8`] or for
    /// an uncompressed texture.
    pub fn level_data(&self, level: u32, texel_bytes: usize) -> Result<Vec<u8>, String> {
        let (w, h, n) = self.dims();
        if level >= n {
            return Err(format!("no level {level}"));
        }
        let len = (w >> level).max(1) as usize * (h >> level).max(1) as usize * texel_bytes;
        let mut offset: usize = 0;
        // SAFETY: tex is live; GetImageOffset writes one offset into its data.
        unsafe {
            let get = (*(*self.0).vtbl)
                .GetImageOffset
                .ok_or("libktx has no GetImageOffset")?;
            check(
                get(self.0 as *mut sys::ktxTexture, level, 0, 0, &mut offset),
                "level offset",
            )?;
            let size = (*self.0).dataSize;
            let data = (*self.0).pData;
            if data.is_null() || offset.checked_add(len).is_none_or(|end| end > size) {
                return Err(format!("level {level} lies outside the data"));
            }
            Ok(std::slice::from_raw_parts(data.add(offset), len).to_vec())
        }
    }
}
