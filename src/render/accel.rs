//! Acceleration structures: one BLAS per mesh (one geometry per primitive),
//! one TLAS with an instance per scene instance.
use crate::gpu::{Buffer, GpuContext, GpuError, GpuResult, VkContext};
use ash::vk;
use gpu_allocator::MemoryLocation;

pub struct AccelStruct {
    pub raw: vk::AccelerationStructureKHR,
    pub address: vk::DeviceAddress,
    pub buffer: Buffer,
}

impl AccelStruct {
    pub fn free(self, ctx: &GpuContext) {
        // The buffer frees itself after this.
        unsafe { ctx.accel.destroy_acceleration_structure(self.raw, None) };
    }
}

/// One triangle geometry of a BLAS.
pub struct TriangleGeometry {
    pub vertex_address: vk::DeviceAddress,
    pub vertex_stride: u64,
    pub vertex_count: u32,
    pub index_address: vk::DeviceAddress,
    pub triangle_count: u32,
    pub opaque: bool,
}

const AS_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR.as_raw()
        | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS.as_raw(),
);

/// Builds an acceleration structure, or rebuilds `existing` in place (its
/// size must suffice; then every descriptor that names it stays valid).
fn build(
    ctx: &GpuContext,
    ty: vk::AccelerationStructureTypeKHR,
    geometries: &[vk::AccelerationStructureGeometryKHR],
    primitive_counts: &[u32],
    name: &str,
    existing: Option<&AccelStruct>,
) -> GpuResult<Option<AccelStruct>> {
    let mut info = vk::AccelerationStructureBuildGeometryInfoKHR::default()
        .ty(ty)
        .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
        .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
        .geometries(geometries);
    let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
    unsafe {
        ctx.accel.get_acceleration_structure_build_sizes(
            vk::AccelerationStructureBuildTypeKHR::DEVICE,
            &info,
            primitive_counts,
            &mut sizes,
        )
    };
    let created = match existing {
        Some(e) => {
            if e.buffer.size < sizes.acceleration_structure_size {
                return Err(GpuError::Unsupported(format!(
                    "{name}: in-place rebuild needs more memory"
                )));
            }
            None
        }
        None => {
            let buffer = Buffer::new(
                ctx,
                name,
                sizes.acceleration_structure_size,
                AS_USAGE,
                MemoryLocation::GpuOnly,
            )?;
            let create = vk::AccelerationStructureCreateInfoKHR::default()
                .buffer(buffer.raw)
                .size(sizes.acceleration_structure_size)
                .ty(ty);
            let raw = unsafe { ctx.accel.create_acceleration_structure(&create, None) }
                .vk("vkCreateAccelerationStructureKHR")?;
            Some(AccelStruct {
                raw,
                address: 0,
                buffer,
            })
        }
    };
    let raw = existing
        .or(created.as_ref())
        .map_or(vk::AccelerationStructureKHR::null(), |a| a.raw);
    let fail = |created: Option<AccelStruct>| {
        if let Some(a) = created {
            a.free(ctx);
        }
    };
    // Scratch offsets must honour the device's alignment (8 on lavapipe, 128 on NVIDIA).
    let align = ctx.caps.scratch_alignment;
    let scratch = match Buffer::with_alignment(
        ctx,
        "as scratch",
        sizes.build_scratch_size + align,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::GpuOnly,
        align,
    ) {
        Ok(s) => s,
        Err(e) => {
            fail(created);
            return Err(e);
        }
    };
    let scratch_address = scratch.address.div_ceil(align) * align;
    info = info
        .dst_acceleration_structure(raw)
        .scratch_data(vk::DeviceOrHostAddressKHR {
            device_address: scratch_address,
        });
    let ranges: Vec<vk::AccelerationStructureBuildRangeInfoKHR> = primitive_counts
        .iter()
        .map(|&c| vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(c))
        .collect();
    let result = ctx.submit_and_wait(|cmd| {
        unsafe {
            ctx.accel
                .cmd_build_acceleration_structures(cmd, &[info], &[&ranges]);
            let barrier = [vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR)
                .dst_access_mask(
                    vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR | vk::AccessFlags::SHADER_READ,
                )];
            ctx.device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR
                    | vk::PipelineStageFlags::ALL_COMMANDS,
                vk::DependencyFlags::empty(),
                &barrier,
                &[],
                &[],
            );
        }
        Ok(())
    });
    drop(scratch);
    if let Err(e) = result {
        fail(created);
        return Err(e);
    }
    Ok(created.map(|a| {
        let address = unsafe {
            ctx.accel.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default()
                    .acceleration_structure(a.raw),
            )
        };
        AccelStruct { address, ..a }
    }))
}

pub fn build_blas(
    ctx: &GpuContext,
    geometries: &[TriangleGeometry],
    name: &str,
) -> GpuResult<AccelStruct> {
    let geos: Vec<vk::AccelerationStructureGeometryKHR> = geometries
        .iter()
        .map(|g| {
            let tri = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
                .vertex_format(vk::Format::R32G32B32_SFLOAT)
                .vertex_data(vk::DeviceOrHostAddressConstKHR {
                    device_address: g.vertex_address,
                })
                .vertex_stride(g.vertex_stride)
                .max_vertex(g.vertex_count.saturating_sub(1))
                .index_type(vk::IndexType::UINT32)
                .index_data(vk::DeviceOrHostAddressConstKHR {
                    device_address: g.index_address,
                });
            vk::AccelerationStructureGeometryKHR::default()
                .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
                .geometry(vk::AccelerationStructureGeometryDataKHR { triangles: tri })
                .flags(if g.opaque {
                    vk::GeometryFlagsKHR::OPAQUE
                } else {
                    vk::GeometryFlagsKHR::NO_DUPLICATE_ANY_HIT_INVOCATION
                })
        })
        .collect();
    let counts: Vec<u32> = geometries.iter().map(|g| g.triangle_count).collect();
    build(
        ctx,
        vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
        &geos,
        &counts,
        name,
        None,
    )?
    .ok_or_else(|| GpuError::Unsupported("BLAS build returned nothing".into()))
}

/// Builds the TLAS; `instances` are (row-major 3x4 transform, BLAS address,
/// custom index). With `existing`, rebuilds it in place (same instance count)
/// and returns None.
pub fn build_tlas(
    ctx: &GpuContext,
    instances: &[([f32; 12], vk::DeviceAddress, u32)],
    existing: Option<&AccelStruct>,
) -> GpuResult<Option<AccelStruct>> {
    let raw: Vec<vk::AccelerationStructureInstanceKHR> = instances
        .iter()
        .map(|(m, blas, custom)| vk::AccelerationStructureInstanceKHR {
            transform: vk::TransformMatrixKHR { matrix: *m },
            instance_custom_index_and_mask: vk::Packed24_8::new(*custom, 0xFF),
            instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(
                0,
                vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE.as_raw() as u8,
            ),
            acceleration_structure_reference: vk::AccelerationStructureReferenceKHR {
                device_handle: *blas,
            },
        })
        .collect();
    let bytes: &[u8] = unsafe {
        std::slice::from_raw_parts(
            raw.as_ptr() as *const u8,
            std::mem::size_of_val(raw.as_slice()),
        )
    };
    let instance_buffer = Buffer::from_data(
        ctx,
        "tlas instances",
        bytes,
        vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR,
    )?;
    let data = vk::AccelerationStructureGeometryInstancesDataKHR::default().data(
        vk::DeviceOrHostAddressConstKHR {
            device_address: instance_buffer.address,
        },
    );
    let geo = [vk::AccelerationStructureGeometryKHR::default()
        .geometry_type(vk::GeometryTypeKHR::INSTANCES)
        .geometry(vk::AccelerationStructureGeometryDataKHR { instances: data })];
    // `instance_buffer` lives until the build (waited for) is done.
    build(
        ctx,
        vk::AccelerationStructureTypeKHR::TOP_LEVEL,
        &geo,
        &[instances.len() as u32],
        "tlas",
        existing,
    )
}

/// Reorders a triangle list (`indices`, three per triangle, into
/// `positions`) so that triangles near each other in space are near each
/// other in the list: the leaf order of a balanced k-d tree over the
/// triangles (see [`spatially_coherent_boxes`]).
///
/// Why: lavapipe's BVH builder (Mesa 25.0) does not sort at all: it builds a
/// balanced binary tree over the primitives in the order it is given them,
/// the first `ceil(n / 2)` on the left, recursively. A mesh stored in
/// vertex-cache order (most exported assets) or at random gets a tree whose
/// boxes overlap almost everywhere; given this order, its tree is ours.
/// Measured on lavapipe (camera rays, 64x64): a shuffled 100k-triangle sphere
/// 0.001 -> 0.55 Mrays/s, ToyCar 0.001 -> 0.15, MetalRoughSpheresNoTextures
/// 0.057 -> 0.70, DamagedHelmet 0.37 -> 0.78; a Morton order did less well on
/// the last two (0.49, 0.75). Hardware builders sort spatially themselves, so
/// for them the order changes nothing.
pub(crate) fn spatially_coherent_triangles(positions: &[[f32; 3]], indices: &[u32]) -> Vec<u32> {
    let boxes: Vec<Aabb> = indices
        .chunks_exact(3)
        .map(|t| {
            let mut b = Aabb::EMPTY;
            for &i in t {
                // An index past the vertex list is the importer's to refuse;
                // here it only must not panic.
                b.grow(&Aabb::point(
                    positions.get(i as usize).copied().unwrap_or([0.0; 3]),
                ));
            }
            b
        })
        .collect();
    spatially_coherent_boxes(&boxes)
        .iter()
        .flat_map(|&t| {
            let t = t as usize * 3;
            [indices[t], indices[t + 1], indices[t + 2]]
        })
        .collect()
}

/// The indices of `points` in the leaf order of a balanced k-d tree (see
/// [`spatially_coherent_boxes`]); non-finite coordinates sort as equal.
#[cfg(test)]
fn spatially_coherent_order(points: &[[f32; 3]]) -> Vec<u32> {
    let boxes: Vec<Aabb> = points.iter().map(|&p| Aabb::point(p)).collect();
    spatially_coherent_boxes(&boxes)
}

/// The indices of `boxes` in the leaf order of a balanced k-d tree over their
/// centres whose every split puts the first `ceil(n / 2)` on the left, exactly
/// where lavapipe's builder splits the list (a tree split at `floor(n / 2)`
/// leaves one primitive of the other half in every odd-sized node's box), and
/// whose axis at each split is the one with the smaller surface-area cost of
/// the two halves.
pub(crate) fn spatially_coherent_boxes(boxes: &[Aabb]) -> Vec<u32> {
    let centres: Vec<[f32; 3]> = boxes.iter().map(Aabb::centre).collect();
    let mut ids: Vec<u32> = (0..boxes.len() as u32).collect();
    let mut keyed = vec![(0f32, 0u32); boxes.len()];
    balanced_split(boxes, &centres, &mut ids, &mut keyed);
    ids
}

/// An axis-aligned box; non-finite coordinates are left out of it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Aabb {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Aabb {
    /// The box of nothing (every `grow` replaces it).
    pub(crate) const EMPTY: Aabb = Aabb {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    /// The box of one point.
    pub(crate) fn point(p: [f32; 3]) -> Aabb {
        let mut b = Aabb::EMPTY;
        for (a, &v) in p.iter().enumerate() {
            if v.is_finite() {
                b.lo[a] = v;
                b.hi[a] = v;
            }
        }
        b
    }

    /// This box grown to hold `other`.
    pub(crate) fn grow(&mut self, other: &Aabb) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(other.lo[a]);
            self.hi[a] = self.hi[a].max(other.hi[a]);
        }
    }

    fn extent(&self, a: usize) -> f32 {
        if self.hi[a] > self.lo[a] {
            self.hi[a] - self.lo[a]
        } else {
            0.0
        }
    }

    /// Half the surface area: the surface-area heuristic's weight.
    fn half_area(&self) -> f64 {
        let [x, y, z] = [0, 1, 2].map(|a| self.extent(a) as f64);
        x * y + y * z + z * x
    }

    /// The centre, 0 on an axis where the box is empty.
    fn centre(&self) -> [f32; 3] {
        [0, 1, 2].map(|a| {
            if self.hi[a] >= self.lo[a] {
                0.5 * self.lo[a] + 0.5 * self.hi[a]
            } else {
                0.0
            }
        })
    }
}

fn balanced_split(boxes: &[Aabb], centres: &[[f32; 3]], ids: &mut [u32], keyed: &mut [(f32, u32)]) {
    // Recursion depth is log2(len): every split halves the range.
    let n = ids.len();
    if n <= 2 {
        return;
    }
    let left = n.div_ceil(2);
    let bounds = |keyed: &[(f32, u32)]| {
        let mut b = Aabb::EMPTY;
        for &(_, i) in keyed {
            b.grow(&boxes[i as usize]);
        }
        b
    };
    let mut best = f64::INFINITY;
    for axis in [0usize, 1, 2] {
        // (key, id) pairs side by side: the selection then runs over one
        // contiguous array, not through the ids into the centres.
        for (k, &i) in keyed.iter_mut().zip(ids.iter()) {
            *k = (centres[i as usize][axis], i);
        }
        keyed.select_nth_unstable_by(left, |x, y| x.0.total_cmp(&y.0));
        let (l, r) = keyed.split_at(left);
        let cost = bounds(l).half_area() * l.len() as f64 + bounds(r).half_area() * r.len() as f64;
        if axis == 0 || cost < best {
            best = cost;
            for (i, &(_, k)) in ids.iter_mut().zip(keyed.iter()) {
                *i = k;
            }
        }
    }
    let (ids_l, ids_r) = ids.split_at_mut(left);
    let (keyed_l, keyed_r) = keyed.split_at_mut(left);
    balanced_split(boxes, centres, ids_l, keyed_l);
    balanced_split(boxes, centres, ids_r, keyed_r);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reordering_keeps_every_triangle_and_groups_neighbours() {
        // Eight small triangles on a line, given in a scrambled order.
        let xs = [5.0f32, 0.0, 7.0, 2.0, 6.0, 1.0, 4.0, 3.0];
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for (t, &x) in xs.iter().enumerate() {
            positions.extend([[x, 0.0, 0.0], [x + 0.5, 0.0, 0.0], [x, 0.5, 0.0]]);
            indices.extend([t as u32 * 3, t as u32 * 3 + 1, t as u32 * 3 + 2]);
        }
        let sorted = spatially_coherent_triangles(&positions, &indices);
        let mut original: Vec<[u32; 3]> = indices.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut reordered: Vec<[u32; 3]> = sorted.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        // Leaves of a balanced split: pairs {0,1} {2,3} {4,5} {6,7} in order.
        let xs_after: Vec<u32> = reordered
            .iter()
            .map(|t| positions[t[0] as usize][0] as u32 / 2)
            .collect();
        assert_eq!(xs_after, [0, 0, 1, 1, 2, 2, 3, 3]);
        original.sort();
        reordered.sort();
        assert_eq!(original, reordered);
    }

    #[test]
    fn every_node_of_the_builders_tree_splits_by_a_plane() {
        // lavapipe's builder takes the list as it is and splits [first, last]
        // after (first + last) / 2. Over our order, each of its nodes must
        // then be one of our k-d cells: the two children's points lie on the
        // two sides of one axis-aligned plane (a split at floor(n / 2) would
        // put a point of the other cell in every odd-sized node).
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(747796405).wrapping_add(2891336453);
            (state >> 8) as f32 / 16777216.0
        };
        for n in [5usize, 37, 101, 999] {
            let points: Vec<[f32; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
            let order = spatially_coherent_order(&points);
            let mut stack = vec![(0usize, n - 1)];
            while let Some((first, last)) = stack.pop() {
                if first >= last {
                    continue;
                }
                let split = (first + last) / 2;
                let side = |range: std::ops::RangeInclusive<usize>, a: usize| {
                    let v = range.map(|i| points[order[i] as usize][a]);
                    v.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| {
                        (lo.min(x), hi.max(x))
                    })
                };
                let separable = (0..3).any(|a| {
                    let (l, r) = (side(first..=split, a), side(split + 1..=last, a));
                    l.1 <= r.0 || r.1 <= l.0
                });
                assert!(separable, "n = {n}: node {first}..={last} mixes two cells");
                stack.push((first, split));
                stack.push((split + 1, last));
            }
        }
    }

    #[test]
    fn hostile_input_does_not_panic() {
        let odd = spatially_coherent_triangles(&[[f32::NAN; 3]], &[0, 0, 9, 0, 0, 0, 1]);
        assert_eq!(odd.len(), 6);
        assert!(spatially_coherent_order(&[]).is_empty());
        let mut order = spatially_coherent_order(&[[f32::INFINITY, 0.0, 1.0]; 5]);
        order.sort();
        assert_eq!(order, [0, 1, 2, 3, 4]);
    }
}
